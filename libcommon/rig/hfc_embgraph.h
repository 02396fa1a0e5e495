/* The embedded deformation graph of METHOD.md section 2, built on a template mesh.
 *
 * Algorithm (docs/rig.md has the details and measured numbers):
 *   1. The mesh graph: one undirected edge per pair of consecutive polygon corners, weighted by
 *      its Euclidean length. Geodesic distance = shortest path over these edges (Dijkstra).
 *   2. Nodes: K vertices by geodesic farthest-point sampling. The first node is the vertex
 *      nearest the centroid of the positions (ties: lowest index); each further node is the
 *      vertex farthest (geodesically) from every node so far (ties: lowest index). Exactly K
 *      nodes, deterministic.
 *   3. Voronoi regions: each vertex belongs to its geodesically nearest node.
 *   4. Node edges: nodes a != b are adjacent when a mesh edge joins a vertex of region a to one
 *      of region b. A connected mesh gives a connected graph (regions are connected sets).
 *   5. Node radius r_k: the largest geodesic distance from node k to an adjacent node, each
 *      distance taken as the shortest d_a(u) + |uv| + d_b(v) over the mesh edges (u, v) between
 *      the two regions. Hence every node lies within 1 radius of its nearest neighbour.
 *   6. Vertex-node weights: the n_vertex_nodes geodesically nearest nodes of each vertex (an
 *      exact k-nearest-seeds Dijkstra), w_ik = exp(-d_ik^2 / (2 r_k^2)), normalised to sum 1,
 *      then quantised to multiples of 2^-24 with the largest weight taking the remainder, so
 *      that the float weights sum to exactly 1. Slots whose weight quantises to 0 are unused
 *      (node -1, weight 0). Every vertex has its own Voronoi node first, so no vertex is left
 *      uncovered.
 * Vertices that no face uses, and meshes of several connected components, are refused (the
 * caller keeps the largest component first: hfc_embgraph_components helps). */
#ifndef HFC_EMBGRAPH_H
#define HFC_EMBGRAPH_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"
#include "geom/hfc_mesh.h"

typedef struct hfc_embgraph_opts {
  size_t n_nodes;        /* K; 0: max(1, round(n_vertices / 8)) */
  size_t n_vertex_nodes; /* node slots per vertex, 1..16; default 4 */
} hfc_embgraph_opts;

/* Plain data, every array owned by the graph (free()'d by hfc_embgraph_free), in the layout
 * of the hfc_character graph fields. */
typedef struct hfc_embgraph {
  size_t n_vertices;
  size_t n_nodes;
  uint32_t *node_vertex;  /* [n_nodes] the mesh vertex each node sits on */
  float *nodes;           /* [3 n_nodes] positions = the vertices' positions */
  float *radius;          /* [n_nodes] r_k, > 0 (see step 5; a lone node gets 1) */
  uint32_t *edge_offsets; /* [n_nodes + 1] CSR */
  uint32_t *edges;        /* [edge_offsets[n_nodes]] sorted per node, symmetric, no loops */
  uint32_t *region;       /* [n_vertices] Voronoi node of each vertex */
  float *region_dist;     /* [n_vertices] geodesic distance to that node */
  size_t n_vertex_nodes;  /* slots per vertex */
  int32_t *vertex_nodes;  /* [n_vertices * n_vertex_nodes], nearest first, -1 unused */
  float *vertex_weights;  /* [n_vertices * n_vertex_nodes], sum exactly 1 per vertex */
} hfc_embgraph;

/* K = 0 (automatic), 4 slots per vertex. */
void hfc_embgraph_opts_default(hfc_embgraph_opts *o);
/* HFC_EINVAL naming the option when it is out of range for a mesh of n_vertices vertices
 * (n_nodes > n_vertices, n_vertex_nodes outside 1..16). */
int hfc_embgraph_opts_check(const hfc_embgraph_opts *o, size_t n_vertices);

/* Connected components of the mesh graph (vertices that no face uses are components of their
 * own). labels [n_vertices] (caller's buffer, may be NULL) gets the component of each vertex,
 * numbered by first vertex; *n_components and *largest (the index of the component with the
 * most vertices, ties: lowest) may be NULL. */
int hfc_embgraph_components(const hfc_mesh *m, uint32_t *labels, size_t *n_components,
                            size_t *largest);

/* Builds the graph (opts NULL: defaults). label names the mesh in messages ("actor.ply: mesh
 * has 3 connected components (largest 5012 of 5100 vertices); keep the largest first").
 * *out is owned by the caller: hfc_embgraph_free. */
int hfc_embgraph_build(const hfc_mesh *m, const hfc_embgraph_opts *opts, const char *label,
                       hfc_embgraph **out);
/* NULL is a no-op. */
void hfc_embgraph_free(hfc_embgraph *g);

/* Copies the graph into c's graph fields (graph_nodes, graph_radius, graph_edge_offsets,
 * graph_edges, n_vertex_nodes, vertex_nodes, vertex_node_weights), freeing what c held there.
 * c->mesh must have g->n_vertices vertices (HFC_EMISMATCH otherwise). g stays the caller's. */
int hfc_embgraph_to_character(const hfc_embgraph *g, hfc_character *c);

/* The quantities of issue 6 criterion 3, measured on a graph (or a character's graph fields,
 * via hfc_embgraph_stats_character). */
typedef struct hfc_embgraph_stats {
  size_t n_nodes;
  size_t n_graph_components; /* 1 when connected */
  size_t n_uncovered;        /* vertices without any used slot */
  double max_weight_error;   /* max over vertices |sum_k w_ik - 1| (in double) */
  double max_nn_ratio;       /* max over nodes: Euclidean distance to the nearest other node /
                                its radius (0 for a single node) */
  double mean_degree;
  double mean_radius;
} hfc_embgraph_stats;

int hfc_embgraph_stats_compute(const hfc_embgraph *g, hfc_embgraph_stats *out);
int hfc_embgraph_stats_character(const hfc_character *c, hfc_embgraph_stats *out);

#endif
