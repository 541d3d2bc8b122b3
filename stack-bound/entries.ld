/* Links the C API's static library alone, for the static stack bound
 * (stack-bound/run.sh): every exported entry point is kept (-u), the code
 * at address 0, and the compiler's .stack_sizes records kept beside it. No
 * memory map: the program is analysed, never run. */
SECTIONS {
  .text 0x0 : { *(.text .text.*) }
  .rodata : { *(.rodata .rodata.*) }
  .data : { *(.data .data.*) }
  .bss : { *(.bss .bss.* COMMON) }
  .stack_sizes 0 (INFO) : { KEEP(*(.stack_sizes)) }
}
