/* Arduino Due, SAM3X8E: 512 KB flash at 0x80000 (both banks), 96 KB SRAM as
 * one block from 0x20070000 (SRAM0's mirror, followed by SRAM1). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00080000, LENGTH = 512K
    RAM (rwx)  : ORIGIN = 0x20070000, LENGTH = 96K
}
INCLUDE link.ld
