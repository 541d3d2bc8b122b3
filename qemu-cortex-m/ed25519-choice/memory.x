/* mps2-an386 (Cortex-M4F) as QEMU models it: 4 MiB code, 4 MiB RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
