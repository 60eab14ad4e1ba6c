#!/usr/bin/env python3
"""The demo's footprint from its ELF section headers (no binutils needed), checked against the issue's budget.

usage: footprint.py ELF [QEMU_OUTPUT]

flash      = every allocated section with contents: .vector_table + .text + .rodata + .data's load image
static RAM = every allocated section in RAM (address >= 0x20000000): .data + .bss + .uninit
peak stack = the firmware's own measurement (`STACK peak=` in QEMU_OUTPUT), painted and scanned on the target

Prints one `footprint:` line per figure and, when EMBEDDED_FOOTPRINT_STRICT=1, exits 1 if a budget is exceeded.
"""

import os
import re
import struct
import sys

FLASH_BUDGET = 64 * 1024
RAM_BUDGET = 32 * 1024
RAM_ORIGIN = 0x20000000
SHF_ALLOC = 0x2
SHT_NOBITS = 8


def sections(path):
    with open(path, "rb") as f:
        elf = f.read()
    if elf[:4] != b"\x7fELF" or elf[4] != 1 or elf[5] != 1:
        sys.exit(f"{path}: not a little-endian ELF32 file")
    shoff, = struct.unpack_from("<I", elf, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", elf, 0x2E)
    headers = [struct.unpack_from("<IIIIII", elf, shoff + i * shentsize) for i in range(shnum)]
    strtab_offset = headers[shstrndx][4]
    for name, kind, flags, addr, _offset, size in headers:
        end = elf.index(b"\0", strtab_offset + name)
        yield elf[strtab_offset + name:end].decode(), kind, flags, addr, size


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    flash, ram, parts = 0, 0, []
    for name, kind, flags, addr, size in sections(sys.argv[1]):
        if not flags & SHF_ALLOC or size == 0:
            continue
        parts.append(f"{name} {size}")
        if kind != SHT_NOBITS:
            flash += size
        if addr >= RAM_ORIGIN:
            ram += size
    print(f"footprint: sections: {', '.join(parts)}")
    verdict = lambda used, budget: "within" if used <= budget else "OVER"
    print(f"footprint: flash {flash} B ({flash / 1024:.1f} KiB): {verdict(flash, FLASH_BUDGET)} the 64 KiB budget")
    print(f"footprint: static RAM (.data + .bss) {ram} B")
    over = flash > FLASH_BUDGET
    if len(sys.argv) == 3:
        with open(sys.argv[2], encoding="utf-8", errors="replace") as f:
            text = f.read()
        peaks = [int(m) for m in re.findall(r"^STACK peak=(\d+)", text, re.M)]
        phases = re.findall(r"^STACK part=(\S+) peak=(\d+)", text, re.M)
        if not peaks:
            sys.exit("footprint: no 'STACK peak=' line in the QEMU output")
        stack = peaks[-1]
        total = ram + stack
        by_phase = ", ".join(f"{p} {b}" for p, b in phases)
        print(f"footprint: peak stack {stack} B ({stack / 1024:.1f} KiB; by phase: {by_phase})")
        print(f"footprint: RAM incl. stack {total} B ({total / 1024:.1f} KiB): "
              f"{verdict(total, RAM_BUDGET)} the 32 KiB budget")
        over = over or total > RAM_BUDGET
    if over and os.environ.get("EMBEDDED_FOOTPRINT_STRICT") == "1":
        sys.exit("footprint: over budget (EMBEDDED_FOOTPRINT_STRICT=1)")


if __name__ == "__main__":
    main()
