/* Per-frame character parameters as JSON (the synthetic studio's gt/params/NNNNNN.json, and what
 * the tracker will write): an object with number arrays "theta" [n_dofs], "alpha" [3], "t" [3]
 * and optionally "beta" [n_blendshapes]; other members (frame, time, landmarks_3d...) are
 * ignored. docs/formats.md, "Character parameters". */
#ifndef HFC_PARAMS_IO_H
#define HFC_PARAMS_IO_H

#include <stddef.h>

#include "character/hfc_character.h"

/* Owned parameter arrays; view() gives the hfc_character_params that borrows them. */
typedef struct hfc_params_frame {
  size_t n_dofs, n_blendshapes;
  double *theta; /* [n_dofs] */
  double alpha[3], t[3];
  double *beta; /* [n_blendshapes], zeros when the file has none */
} hfc_params_frame;

/* Parses JSON text (n bytes) for a character with n_dofs dofs and n_blendshapes shapes: array
 * lengths must match exactly and every number be finite. label names the input in messages.
 * Fills *out (release with hfc_params_frame_clear). */
int hfc_params_parse(const char *text, size_t n, const char *label, size_t n_dofs,
                     size_t n_blendshapes, hfc_params_frame *out);
int hfc_params_read(const char *path, size_t n_dofs, size_t n_blendshapes, hfc_params_frame *out);
void hfc_params_frame_clear(hfc_params_frame *p);
/* The evaluator's parameter view (borrows p; no embedded deformation, no displacements). */
hfc_character_params hfc_params_frame_view(const hfc_params_frame *p);

#endif
