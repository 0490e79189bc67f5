/* STM32F405RG: 1 MiB flash, 128 KiB SRAM (SRAM1 112 KiB + SRAM2 16 KiB,
   contiguous), 64 KiB core-coupled RAM (RM0090 §2.3). CCM is not used:
   QEMU 7.2's netduinoplus2 does not model it. The stack is at the top of
   SRAM, growing down toward the statics (cortex-m-rt's default). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
