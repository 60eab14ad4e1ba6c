#!/usr/bin/env python3
"""The firmwares' footprints from their ELF section headers (no binutils needed), checked against the budget.

usage: footprint.py BUILD:NAME=ELF:[QEMU_OUTPUT] ...

flash      = every allocated section with contents: .vector_table + .text + .rodata + .data's load image
static RAM = every allocated section in RAM (address >= 0x20000000): .data + .bss + .uninit
peak stack = the firmware's own measurement (`STACK peak=` in QEMU_OUTPUT), painted and scanned on the target;
             without an output (the stm32f4 build, whose log only a probe reads) the RAM check is the
             firmware's own: it compares static data + its stack peak with 32 KiB and fails its exit status

Prints a table, one row per firmware, and, when EMBEDDED_FOOTPRINT_STRICT=1, exits 1 if any is over budget.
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


def footprint(elf):
    flash, ram = 0, 0
    for _name, kind, flags, addr, size in sections(elf):
        if not flags & SHF_ALLOC or size == 0:
            continue
        if kind != SHT_NOBITS:
            flash += size
        if addr >= RAM_ORIGIN:
            ram += size
    return flash, ram


def stack_peak(output):
    with open(output, encoding="utf-8", errors="replace") as f:
        text = f.read()
    peaks = [int(m) for m in re.findall(r"^STACK peak=(\d+)", text, re.M)]
    if not peaks:
        sys.exit(f"footprint: no 'STACK peak=' line in {output}")
    return peaks[-1]


def main():
    if len(sys.argv) < 2 or any("=" not in a or ":" not in a for a in sys.argv[1:]):
        sys.exit(__doc__)
    over = []
    print(f"footprint: {'build':<12} {'firmware':<28} {'flash B':>8} {'static RAM B':>13} {'stack B':>8} "
          f"{'RAM+stack B':>12}  budget (64 KiB flash, 32 KiB RAM)")
    for arg in sys.argv[1:]:
        label, rest = arg.split("=", 1)
        build, name = label.split(":", 1)
        elf, output = rest.rsplit(":", 1)
        flash, ram = footprint(elf)
        verdict = []
        if flash > FLASH_BUDGET:
            verdict.append("flash OVER")
        if output:
            stack = stack_peak(output)
            total = ram + stack
            if total > RAM_BUDGET:
                verdict.append("RAM OVER")
            cells = f"{stack:>8} {total:>12}"
        else:
            cells = f"{'-':>8} {'-':>12}"
            verdict.append("flash within; RAM+stack checked by the firmware (its exit status)")
        if any("OVER" in v for v in verdict):
            over.append(f"{build} {name}")
        print(f"footprint: {build:<12} {name:<28} {flash:>8} {ram:>13} {cells}  "
              f"{', '.join(verdict) if verdict else 'within'}")
    if over:
        print(f"footprint: over budget: {', '.join(over)}")
        if os.environ.get("EMBEDDED_FOOTPRINT_STRICT") == "1":
            sys.exit("footprint: over budget (EMBEDDED_FOOTPRINT_STRICT=1)")


if __name__ == "__main__":
    main()
