/* STM32F407VG (e.g. the STM32F4DISCOVERY board; reference manual RM0090, section 2.3):
 *   0x08000000 .. 0x080fffff  flash, 1 MiB
 *   0x20000000 .. 0x2001ffff  SRAM1 (112 KiB) + SRAM2 (16 KiB), contiguous
 * (The 64 KiB CCM RAM at 0x10000000 is not used.) The footprint budget (64 KiB flash, 32 KiB RAM with the
 * stack) is checked by run.sh, not imposed here. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
