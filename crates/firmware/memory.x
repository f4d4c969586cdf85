/* QEMU's mps2-an386 maps 4 MiB of code memory at 0 and 4 MiB of RAM at
   0x20000000. The image is linked into the memory of a 168 MHz Cortex-M4F
   part (1 MiB flash, 128 KiB SRAM, as an STM32F405/407), so a link error
   says it would not fit there. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
