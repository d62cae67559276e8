/* Memory of QEMU's `mps2-an386` (Arm MPS2 board, AN386 FPGA image: Cortex-M4 with FPU).
 * QEMU maps, as on the board (AN386 shares the AN385 memory map):
 *   0x0000_0000 .. 0x003f_ffff  ZBT SSRAM1, 4 MiB: code memory, QEMU loads the ELF here;
 *   0x2000_0000 .. 0x203f_ffff  ZBT SSRAM2/3, 4 MiB: data.
 * On a real board with flash, replace this file with the chip's flash and RAM (see README). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
