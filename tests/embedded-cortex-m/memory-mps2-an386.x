/* QEMU's MPS2 AN386 (Cortex-M4F) memory map, as AN385 (hw/arm/mps2.c):
 *   0x00000000 .. 0x003fffff  ZBT SSRAM1, 4 MiB: code (QEMU loads -kernel here; the vector table sits at 0)
 *   0x20000000 .. 0x203fffff  ZBT SSRAM2/3, 4 MiB: data
 * The board's full sizes are used so the demo always runs; the footprint budget (64 KiB flash, 32 KiB RAM
 * with the stack) is measured and checked by run.sh, not imposed here. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
