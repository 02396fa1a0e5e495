/* Quadric error metric decimation (Garland and Heckbert, "Surface simplification using
 * quadric error metrics", SIGGRAPH 1997) of a closed triangle mesh to a target vertex count.
 *
 * Each vertex carries the sum of the area-weighted squared-distance quadrics of its faces'
 * planes; an edge (u, v) costs the quadric error of its best position (the minimiser of
 * Q_u + Q_v when well conditioned, else the best of u, v and the midpoint). Edges are
 * collapsed cheapest first from a binary heap ordered by (cost, smaller vertex index, larger
 * vertex index), so the result is deterministic. A collapse is refused when it would
 *  - break the link condition (u and v share neighbours other than the two opposite corners
 *    of the edge's faces), which keeps an edge-manifold closed mesh manifold and its genus;
 *  - flip a face (its normal turns by more than max_normal_turn_deg) or make one degenerate;
 *  - leave fewer than 4 vertices.
 * Only manifold edges (exactly two faces) are collapsed, so boundaries stay as they are. */
#ifndef HFC_QEM_H
#define HFC_QEM_H

#include <stddef.h>

#include "geom/hfc_mesh.h"

typedef struct hfc_qem_opts {
  size_t target_vertices;     /* stop at this many vertices (default 5000) */
  double max_normal_turn_deg; /* flip test (default 80) */
} hfc_qem_opts;

hfc_qem_opts hfc_qem_opts_default(void);

/* Decimates the triangle mesh m (only positions and faces are used; HFC_EINVAL naming label
 * for a non-triangle face or a target < 4). A mesh already at or below the target is copied. The
 * result has more vertices than the target only when every remaining collapse is refused.
 * *out: caller frees with hfc_mesh_free;
 * vertices and faces are compacted in their original order. */
int hfc_qem_decimate(const hfc_mesh *m, const hfc_qem_opts *opts, const char *label,
                     hfc_mesh **out);

#endif
