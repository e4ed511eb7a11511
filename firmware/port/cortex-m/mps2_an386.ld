/* mps2_an386.ld - QEMU mps2-an386 (Cortex-M4F), bare metal.
 * Memory map (QEMU hw/arm/mps2.c, AN385/AN386 case):
 *   0x00000000 ZBT SSRAM1, 4 MiB  - vector table + code + rodata (+ .data LMA)
 *   0x20000000 ZBT SSRAM2/3, 4 MiB - .data, .bss, heap, stack
 * SSRAM1 is RAM in QEMU, but it is treated here as if it were flash so the
 * image is laid out like a real part: .data is copied by Reset_Handler. */
ENTRY(Reset_Handler)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

_stack_size = 0x4000;   /* 16 KiB main stack (MSP); see the .su files */

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > CODE

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > CODE

    . = ALIGN(4);
    _sidata = .;

    .data : AT(_sidata)
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    /* newlib-nano's _sbrk (nosys) grows from 'end' */
    . = ALIGN(8);
    end = .;
    _end = .;

    _estack = ORIGIN(RAM) + LENGTH(RAM);
    ASSERT(_estack - _stack_size >= end, "RAM overflow: .data+.bss overlap the stack")
}
