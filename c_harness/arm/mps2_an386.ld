/* mps2_an386.ld - memory map of the ARM MPS2 board with the AN386 (Cortex-M4) image, as QEMU models
 * it (-machine mps2-an386): 4 MiB ZBT SSRAM1 at 0x00000000 holds the vector table and code (loaded
 * by -kernel, read-only by convention, "flash" below), 4 MiB ZBT SSRAM2/3 at 0x20000000 the data. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)

/* the stack grows down from the top of RAM; _sbrk (newlib's printf) takes the heap above .bss */
_estack = ORIGIN(RAM) + LENGTH(RAM);
_stack_size = 256K;

SECTIONS
{
    .vectors : { LONG(_estack) KEEP(*(.vectors)) } > FLASH
    .text :
    {
        *(.text*)
        *(.rodata*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx : { __exidx_start = .; *(.ARM.exidx*) __exidx_end = .; } > FLASH
    .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array*)) PROVIDE_HIDDEN(__preinit_array_end = .); } > FLASH
    .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array*)) PROVIDE_HIDDEN(__init_array_end = .); } > FLASH
    .fini_array : { PROVIDE_HIDDEN(__fini_array_start = .); KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array*)) PROVIDE_HIDDEN(__fini_array_end = .); } > FLASH
    _sidata = LOADADDR(.data);
    .data :
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(8);
        _ebss = .;
    } > RAM
    _heap_start = _ebss;
    _heap_end = _estack - _stack_size;
}
