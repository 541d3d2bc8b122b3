/* The eight blobs in flash (four networks, two feature densities, the two golden networks signed), as the bytes a calibration sector would
 * hold: `<name>` and `<name>_len` for each (paths from ualfd_blob_paths.h). */
#include "ualfd_blob_paths.h"

.macro blob name, path
  .section .rodata.\name, "a"
  .balign 8
  .global \name
\name:
  .incbin "\path"
\name\()_end:
  .balign 4
  .global \name\()_len
\name\()_len:
  .word \name\()_end - \name
.endm

blob blob_paper_f32, UALFD_BLOB_PAPER_F32
blob blob_paper_fixed, UALFD_BLOB_PAPER_FIXED
blob blob_drive_f32, UALFD_BLOB_DRIVE_F32
blob blob_drive_fixed, UALFD_BLOB_DRIVE_FIXED
blob blob_density_f32, UALFD_BLOB_DENSITY_F32
blob blob_density_fixed, UALFD_BLOB_DENSITY_FIXED
blob blob_signed_f32, UALFD_BLOB_SIGNED_F32
blob blob_signed_fixed, UALFD_BLOB_SIGNED_FIXED

  .section .note.GNU-stack, "", %progbits
