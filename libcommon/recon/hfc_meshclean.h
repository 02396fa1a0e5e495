/* Clean-up of reconstructed triangle meshes: welding, connected components, trimming with a
 * point predicate (the visual hull), hole filling, and the watertightness check.
 *
 * Every function takes and returns triangle meshes (geom/hfc_mesh.h, every face 3 corners;
 * only positions and faces are used and produced, other arrays are dropped).
 *
 * Watertight, as checked by hfc_meshclean_check (and required of hfc-template's output):
 *  - every undirected edge is shared by exactly 2 faces (no boundary, no non-manifold edge);
 *  - the two faces of an edge use it in opposite directions (consistent orientation);
 *  - every vertex is manifold: its faces form a single fan (one cycle around it), and every
 *    vertex is used by at least one face;
 *  - no face repeats a vertex (degenerate index triple).
 * The signed volume is reported too; hfc_meshclean_orient_outward makes it positive (faces
 * counter-clockwise seen from outside). */
#ifndef HFC_MESHCLEAN_H
#define HFC_MESHCLEAN_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_mesh.h"

typedef struct hfc_meshclean_report {
  size_t n_vertices, n_faces, n_edges;
  size_t n_components;           /* face components connected through shared edges */
  size_t n_boundary_edges;       /* edges with 1 face */
  size_t n_nonmanifold_edges;    /* edges with > 2 faces */
  size_t n_misoriented_edges;    /* 2-face edges used twice in the same direction */
  size_t n_nonmanifold_vertices; /* vertices whose faces are not one fan */
  size_t n_unused_vertices;      /* vertices of no face */
  size_t n_degenerate_faces;     /* faces repeating a vertex index */
  long euler;                    /* V - E + F */
  long genus;                    /* (2 C - euler) / 2 when watertight, else -1 */
  double signed_volume;          /* divergence theorem; > 0 for outward orientation */
  int watertight;                /* 1 when every count above that must be 0 is 0 */
} hfc_meshclean_report;

/* Checks m (a triangle mesh; HFC_EINVAL naming label otherwise) and fills *r. The mesh need
 * not be watertight: the report says what is wrong. */
int hfc_meshclean_check(const hfc_mesh *m, const char *label, hfc_meshclean_report *r);
/* One line for logs and errors: "watertight, 1 component, genus 0" or
 * "not watertight: 12 boundary edges, 2 non-manifold vertices". buf of cap bytes. */
void hfc_meshclean_report_str(const hfc_meshclean_report *r, char *buf, size_t cap);

/* New mesh with vertices of identical position merged, faces repeating a vertex dropped, and
 * unused vertices removed (order kept). *out: caller frees with hfc_mesh_free. */
int hfc_meshclean_weld(const hfc_mesh *m, hfc_mesh **out);

/* New mesh with only the largest edge-connected face component (most faces; ties: the one
 * holding the smallest face index). *n_components (may be NULL) receives the count before. */
int hfc_meshclean_largest_component(const hfc_mesh *m, hfc_mesh **out, size_t *n_components);

/* Point predicate: 1 keep (inside), 0 remove. ctx is the caller's. */
typedef int (*hfc_meshclean_inside_fn)(void *ctx, const double X[3]);

/* Trims m to a region and closes it again:
 *  1. removes the faces whose centroid is outside (inside(ctx, centroid) == 0);
 *  2. repeatedly removes faces at non-manifold edges and at vertices where boundary loops
 *     touch, so that every boundary is a set of simple loops;
 *  3. fills each loop with a fan around a new vertex at the loop's centroid (loops of 3 with
 *     one triangle);
 *  4. keeps the largest component.
 * *n_removed (may be NULL): faces removed in step 1. HFC_EINVAL (naming label) when nothing
 * is left. *out: caller frees with hfc_mesh_free. The result is normally watertight; callers
 * check with hfc_meshclean_check. */
int hfc_meshclean_trim(const hfc_mesh *m, hfc_meshclean_inside_fn inside, void *ctx,
                       const char *label, hfc_mesh **out, size_t *n_removed);

/* Fills every boundary loop of m as in step 3 above (steps 2-3 only). */
int hfc_meshclean_fill_holes(const hfc_mesh *m, hfc_mesh **out);

/* Reverses every face in place when the signed volume is negative. */
int hfc_meshclean_orient_outward(hfc_mesh *m);

/* New triangle mesh from plain arrays (copied): xyz [3 nv], tris [3 nt]. */
int hfc_meshclean_from_arrays(const float *xyz, size_t nv, const uint32_t *tris, size_t nt,
                              hfc_mesh **out);

#endif
