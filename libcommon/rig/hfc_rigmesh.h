/* Checks and repairs of a template mesh before rigging (issue 6, criterion 5).
 *
 * Edges are the undirected corner pairs of every polygon. An edge used by more than two faces
 * is NON-MANIFOLD: bone heat's Laplacian and the inside tests assume a 2-manifold, so such a
 * mesh is refused. Edges used once are boundary edges (holes): accepted, reported. Components
 * are the face-connected parts (faces sharing a vertex); vertices used by no face belong to no
 * component. */
#ifndef HFC_RIGMESH_H
#define HFC_RIGMESH_H

#include <stddef.h>
#include <stdint.h>

#include "geom/hfc_mesh.h"

typedef struct hfc_rigmesh_report {
  size_t n_components;
  size_t largest_vertices;   /* vertices of the largest component */
  size_t n_unused_vertices;  /* in no face */
  size_t n_boundary_edges;
  size_t n_nonmanifold_edges;
  uint32_t nonmanifold_edge[2]; /* the first one found (lowest vertex pair) */
  size_t nonmanifold_faces;     /* faces on that edge */
} hfc_rigmesh_report;

/* Fills *rep. Never fails on a valid mesh except for memory. */
int hfc_rigmesh_analyse(const hfc_mesh *m, hfc_rigmesh_report *rep);

/* The faces of the largest component (most vertices; ties: lowest first vertex) as a new mesh,
 * vertices in their original order; *vertex_map [out->n_vertices] gives their original indices
 * (caller frees with free(); may be NULL). *out: caller frees with hfc_mesh_free. */
int hfc_rigmesh_largest_component(const hfc_mesh *m, hfc_mesh **out, uint32_t **vertex_map);

/* Welds vertices with bit-identical positions (the seams of a glTF or OBJ mesh split for UVs or
 * normals) into a new mesh of positions and faces only; a face that repeats a vertex after
 * welding loses the repeat (and is dropped below 3 corners). *map [m->n_vertices] gives each
 * original vertex's index in *out (caller frees both: free(), hfc_mesh_free). Welded vertices
 * are numbered in order of their first original vertex. */
int hfc_rigmesh_weld(const hfc_mesh *m, hfc_mesh **out, uint32_t **map);

#endif
