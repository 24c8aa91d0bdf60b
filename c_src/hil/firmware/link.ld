/* link.ld - the sections of both boards; board_<name>.ld gives MEMORY
 * (FLASH, RAM) and includes this file. Stack at the top of RAM, heap between
 * .bss and the stack (newlib's stdio takes its buffers from it). */
ENTRY(Reset_Handler)
_stack_size = 0x4000;

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _sidata = LOADADDR(.data);
    .data : {
        _sdata = .;
        *(.data*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    .bss (NOLOAD) : {
        _sbss = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(8);
        _ebss = .;
    } > RAM
    _end = _ebss;
    _estack = ORIGIN(RAM) + LENGTH(RAM);
    _heap_limit = _estack - _stack_size;
    ASSERT(_ebss + 0x2000 <= _heap_limit, "RAM: .data + .bss leave no 8 KB heap under the 16 KB stack")
}
