/* Memory map of QEMU's mps2-an386 (Cortex-M4F): code in SSRAM1 at 0x0, data in SSRAM2/3
 * at 0x20000000. The allocator's object code is placed first and bracketed by
 * __recopt_start/__recopt_end, so that recopt's harness can count the instructions
 * executed inside it (and inside what it calls) from QEMU's execution trace. */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(Reset_Handler)
STACK_SIZE = 0x4000;

SECTIONS
{
  .vectors : { KEEP(*(.vectors)) } > CODE
  .text :
  {
    . = ALIGN(16);
    __recopt_start = .;
    *allocator.o(.text .text.*)
    *libm.a:*(.text .text.*)
    *libgcc.a:*(.text .text.*)
    __recopt_end = .;
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE
  .ARM.exidx : { *(.ARM.exidx*) } > CODE
  __etext = .;
  .data : AT(__etext)
  {
    __data_start__ = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end__ = .;
  } > RAM
  .bss (NOLOAD) :
  {
    __bss_start__ = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end__ = .;
    end = .;
  } > RAM
  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_limit__ = .;
    . = . + STACK_SIZE;
    __stack_top__ = .;
  } > RAM
}
