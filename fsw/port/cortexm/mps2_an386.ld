/* Memory map of the Arm MPS2 AN386 (Cortex-M4F) as QEMU's mps2-an386 models it:
 * ZBT SSRAM1 at 0x00000000 stands in for flash (QEMU loads the ELF there and
 * takes the initial SP and reset vector from its first two words), SSRAM2/3 at
 * 0x20000000 is the data RAM.  The boards have 4 MiB of each; the lengths below
 * are deliberately those of a small CubeSat OBC MCU (256 KiB flash, 64 KiB RAM)
 * so that the link itself fails when the image outgrows such a part.
 * FLASH_KIB / RAM_KIB / STACK_BYTES can be overridden from the command line:
 *   -Wl,--defsym=STACK_BYTES=4096                                           */
FLASH_KIB   = DEFINED(FLASH_KIB)   ? FLASH_KIB   : 256;
RAM_KIB     = DEFINED(RAM_KIB)     ? RAM_KIB     : 64;
STACK_BYTES = DEFINED(STACK_BYTES) ? STACK_BYTES : 8192;

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH

    /* Unwind tables pulled in by libgcc/libm objects; kept in flash. */
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH

    .data : ALIGN(4)
    {
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM AT > FLASH
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        __bss_start__ = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM

    /* The stack is a reserved block at the end of the used RAM, so RAM use
     * reported by `size` includes it and an overflow runs into nothing
     * that holds data (the bench harness paints it to measure use). */
    .stack (NOLOAD) : ALIGN(8)
    {
        __stack_limit__ = .;
        . = . + STACK_BYTES;
        . = ALIGN(8);
        __stack_top__ = .;
    } > RAM

    /* No heap: the flight code never allocates. Nothing defines end/_end, so
     * a stray malloc (newlib's _sbrk needs `end`) fails to link. */

    ASSERT(__data_load__ + SIZEOF(.data) <= ORIGIN(FLASH) + FLASH_KIB * 1024,
           "image does not fit the OBC flash budget (FLASH_KIB)")
    ASSERT(__stack_top__ <= ORIGIN(RAM) + RAM_KIB * 1024,
           "data + bss + stack do not fit the OBC RAM budget (RAM_KIB)")

    /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) }
}
