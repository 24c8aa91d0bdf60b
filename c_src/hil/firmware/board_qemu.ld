/* The mps2-an385 machine QEMU emulates, held to the Arduino Due's sizes so
 * that what fits here fits there: 512 KB code, 96 KB RAM. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 512K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 96K
}
INCLUDE link.ld
