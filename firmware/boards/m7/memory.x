/* A 1 MiB-SRAM, 2 MiB-flash Cortex-M7 (STM32H743 / i.MX RT1062 class),
   emulated on QEMU's mps2-an500: its ZBT SSRAM1 (4 MiB at 0x0, where the
   core boots) stands for the flash and ZBT SSRAM2/3 (4 MiB at 0x2000_0000)
   for the SRAM, each limited here to the class's size so that the link
   fails if the firmware would not fit the real part. The stack is at the
   top of RAM, growing down toward the statics (cortex-m-rt's default). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 2M
  RAM   : ORIGIN = 0x20000000, LENGTH = 1M
}
