/* hfc-rig --preview: one picture of a rigged character in its rest pose, one or two views side
 * by side (front: looking along -Z at the actor, who faces +Z; side: looking along -X, the
 * actor's right side... the view from +X), orthographic-like long-focal pinhole cameras framing
 * the mesh's bounds.
 *   - surface: each joint has a distinct colour (hue = j * golden angle, HSV s 0.75, v 1); a
 *     vertex's colour is the skin-weighted blend of its joints' colours (grey when unskinned),
 *     interpolated over the triangles and shaded by |n . view| (0.35 + 0.65 |cos|);
 *   - graph: node edges as thin dark lines, nodes as small dots, drawn only where not hidden by
 *     the surface (depth test with a tolerance of 2% of the mesh height);
 *   - skeleton: every bone (joint to parent) as a white 2-pixel line with black joint dots,
 *     drawn over everything. */
#ifndef HFC_RIG_PREVIEW_H
#define HFC_RIG_PREVIEW_H

#include "character/hfc_character.h"
#include "core/hfc_image.h"

typedef struct hfc_rig_preview_opts {
  int size;          /* pixels of each (square) view, 16..4096; default 512 */
  int n_views;       /* 1 (front) or 2 (front, side); default 2 */
  int draw_weights;  /* default 1; 0: plain grey surface */
  int draw_graph;    /* default 1 (no effect without a graph) */
  int draw_skeleton; /* default 1 */
} hfc_rig_preview_opts;

void hfc_rig_preview_opts_default(hfc_rig_preview_opts *o);
int hfc_rig_preview_opts_check(const hfc_rig_preview_opts *o);

/* Renders the picture: RGB8, (size * n_views) x size, background dark grey (40, 40, 40).
 * *out: caller frees with hfc_image_free. opts NULL: defaults. */
int hfc_rig_preview_render(const hfc_character *c, const hfc_rig_preview_opts *opts,
                           hfc_image **out);
/* Renders and writes a PNG atomically to path. */
int hfc_rig_preview_write(const char *path, const hfc_character *c,
                          const hfc_rig_preview_opts *opts);

#endif
