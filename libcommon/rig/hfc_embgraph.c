/* Embedded graph: geodesic farthest-point sampling, Voronoi regions, region adjacency, node
 * radii and k-nearest-node weights (outline in hfc_embgraph.h). */
#include "rig/hfc_embgraph.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

#define MAX_SLOTS 16

/* Undirected mesh graph, CSR, each edge stored in both directions. */
typedef struct mesh_graph {
  size_t n;
  uint32_t *off; /* [n + 1] */
  uint32_t *adj; /* [off[n]] */
  double *len;   /* [off[n]] */
} mesh_graph;

static void mesh_graph_free(mesh_graph *g) {
  free(g->off);
  free(g->adj);
  free(g->len);
  memset(g, 0, sizeof *g);
}

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

static int mesh_graph_build(const hfc_mesh *m, mesh_graph *g) {
  memset(g, 0, sizeof *g);
  size_t nc = hfc_mesh_n_corners(m);
  uint64_t *keys = NULL;
  int rc = 0;
  g->n = m->n_vertices;
  HFC_NEW_ARRAY(keys, nc ? nc : 1);
  HFC_NEW_ZEROED(g->off, g->n + 1);
  if (!keys || !g->off) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "embedded graph: out of memory");
  size_t nk = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t b = m->face_offsets[f], e = m->face_offsets[f + 1];
    for (uint32_t c = b; c < e; c++) {
      uint32_t u = m->face_vertices[c], v = m->face_vertices[c + 1 < e ? c + 1 : b];
      if (u == v) continue;
      uint32_t lo = u < v ? u : v, hi = u < v ? v : u;
      keys[nk++] = ((uint64_t)lo << 32) | hi;
    }
  }
  qsort(keys, nk, sizeof *keys, cmp_u64);
  size_t nu = 0;
  for (size_t i = 0; i < nk; i++)
    if (nu == 0 || keys[nu - 1] != keys[i]) keys[nu++] = keys[i];
  for (size_t i = 0; i < nu; i++) {
    g->off[(keys[i] >> 32) + 1]++;
    g->off[(keys[i] & 0xffffffffu) + 1]++;
  }
  for (size_t i = 0; i < g->n; i++) g->off[i + 1] += g->off[i];
  HFC_NEW_ARRAY(g->adj, 2 * nu + 1);
  HFC_NEW_ARRAY(g->len, 2 * nu + 1);
  uint32_t *fill = NULL;
  HFC_NEW_ARRAY(fill, g->n + 1);
  if (!g->adj || !g->len || !fill) {
    free(fill);
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "embedded graph: out of memory");
  }
  memcpy(fill, g->off, g->n * sizeof *fill);
  const float *P = m->positions;
  for (size_t i = 0; i < nu; i++) {
    uint32_t u = (uint32_t)(keys[i] >> 32), v = (uint32_t)(keys[i] & 0xffffffffu);
    double dx = (double)P[3 * u] - P[3 * v], dy = (double)P[3 * u + 1] - P[3 * v + 1],
           dz = (double)P[3 * u + 2] - P[3 * v + 2];
    double l = sqrt(dx * dx + dy * dy + dz * dz);
    g->adj[fill[u]] = v;
    g->len[fill[u]++] = l;
    g->adj[fill[v]] = u;
    g->len[fill[v]++] = l;
  }
  free(fill);
out:
  free(keys);
  if (rc < 0) mesh_graph_free(g);
  return rc;
}

/* Binary min-heap of (d, a, b), ordered by d, then a, then b (deterministic ties). */
typedef struct heap_item {
  double d;
  uint32_t a, b;
} heap_item;

typedef struct heap {
  heap_item *items;
  size_t n, cap;
} heap;

static int item_less(const heap_item *x, const heap_item *y) {
  if (x->d != y->d) return x->d < y->d;
  if (x->a != y->a) return x->a < y->a;
  return x->b < y->b;
}

static int heap_push(heap *h, double d, uint32_t a, uint32_t b) {
  if (h->n == h->cap) {
    size_t nc = h->cap ? 2 * h->cap : 1024;
    heap_item *ni = hfc_realloc_array(h->items, nc, sizeof *ni);
    if (!ni) return hfc_error_set(HFC_ENOMEM, "embedded graph: out of memory (heap)");
    h->items = ni;
    h->cap = nc;
  }
  size_t i = h->n++;
  heap_item it = {d, a, b};
  while (i > 0) {
    size_t p = (i - 1) / 2;
    if (!item_less(&it, &h->items[p])) break;
    h->items[i] = h->items[p];
    i = p;
  }
  h->items[i] = it;
  return 0;
}

static heap_item heap_pop(heap *h) {
  heap_item top = h->items[0];
  heap_item last = h->items[--h->n];
  size_t i = 0;
  for (;;) {
    size_t l = 2 * i + 1, r = l + 1, s = i;
    const heap_item *best = &last;
    if (l < h->n && item_less(&h->items[l], best)) {
      s = l;
      best = &h->items[l];
    }
    if (r < h->n && item_less(&h->items[r], best)) s = r;
    if (s == i) break;
    h->items[i] = h->items[s];
    i = s;
  }
  if (h->n > 0) h->items[i] = last;
  return top;
}

void hfc_embgraph_opts_default(hfc_embgraph_opts *o) {
  o->n_nodes = 0;
  o->n_vertex_nodes = 4;
}

int hfc_embgraph_opts_check(const hfc_embgraph_opts *o, size_t n_vertices) {
  HFC_RETURN_ERROR_IF(o->n_nodes > n_vertices, HFC_EINVAL,
                      "embedded graph: %zu nodes requested, but the mesh has %zu vertices",
                      o->n_nodes, n_vertices);
  HFC_RETURN_ERROR_IF(o->n_vertex_nodes < 1 || o->n_vertex_nodes > MAX_SLOTS, HFC_EINVAL,
                      "embedded graph: %zu nodes per vertex, expected 1..%d", o->n_vertex_nodes,
                      MAX_SLOTS);
  return 0;
}

static uint32_t uf_find(uint32_t *p, uint32_t x) {
  while (p[x] != x) {
    p[x] = p[p[x]];
    x = p[x];
  }
  return x;
}

int hfc_embgraph_components(const hfc_mesh *m, uint32_t *labels, size_t *n_components,
                            size_t *largest) {
  size_t n = m->n_vertices;
  uint32_t *p = NULL, *lab = NULL, *cnt = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(p, n + 1);
  HFC_NEW_ARRAY(lab, n + 1);
  HFC_NEW_ZEROED(cnt, n + 1);
  if (!p || !lab || !cnt) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "mesh components: out of memory");
  for (size_t i = 0; i < n; i++) p[i] = (uint32_t)i;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t b = m->face_offsets[f], e = m->face_offsets[f + 1];
    for (uint32_t c = b + 1; c < e; c++) {
      uint32_t x = uf_find(p, m->face_vertices[b]), y = uf_find(p, m->face_vertices[c]);
      if (x != y) p[x > y ? x : y] = x < y ? x : y;
    }
  }
  /* Roots are the smallest vertex of each set, so numbering by first vertex is one pass. */
  size_t nc = 0, best = 0;
  for (size_t i = 0; i < n; i++) {
    uint32_t r = uf_find(p, (uint32_t)i);
    lab[i] = (r == i) ? (uint32_t)nc++ : lab[r];
    cnt[lab[i]]++;
  }
  for (size_t c = 1; c < nc; c++)
    if (cnt[c] > cnt[best]) best = c;
  if (labels) memcpy(labels, lab, n * sizeof *lab);
  if (n_components) *n_components = nc;
  if (largest) *largest = best;
out:
  free(p);
  free(lab);
  free(cnt);
  return rc;
}

void hfc_embgraph_free(hfc_embgraph *g) {
  if (!g) return;
  free(g->node_vertex);
  free(g->nodes);
  free(g->radius);
  free(g->edge_offsets);
  free(g->edges);
  free(g->region);
  free(g->region_dist);
  free(g->vertex_nodes);
  free(g->vertex_weights);
  free(g);
}

/* Geodesic FPS with one pruned Dijkstra per new node; fills node_vertex, region, region_dist. */
static int sample_nodes(const hfc_mesh *m, const mesh_graph *mg, hfc_embgraph *g) {
  size_t n = mg->n;
  double *dist = NULL;
  heap h = {0};
  int rc = 0;
  HFC_NEW_ARRAY(dist, n);
  if (!dist) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "embedded graph: out of memory");
  for (size_t i = 0; i < n; i++) dist[i] = INFINITY;
  double c[3] = {0, 0, 0};
  for (size_t i = 0; i < n; i++)
    for (int k = 0; k < 3; k++) c[k] += m->positions[3 * i + k];
  for (int k = 0; k < 3; k++) c[k] /= (double)n;
  size_t seed = 0;
  double best = INFINITY;
  for (size_t i = 0; i < n; i++) {
    double d = 0;
    for (int k = 0; k < 3; k++) d += (m->positions[3 * i + k] - c[k]) * (m->positions[3 * i + k] - c[k]);
    if (d < best) {
      best = d;
      seed = i;
    }
  }
  for (size_t k = 0; k < g->n_nodes; k++) {
    if (k > 0) {
      /* farthest vertex from all nodes so far; ties: lowest index */
      double far = -1;
      for (size_t i = 0; i < n; i++)
        if (dist[i] > far) {
          far = dist[i];
          seed = i;
        }
    }
    g->node_vertex[k] = (uint32_t)seed;
    h.n = 0;
    HFC_CHECK_GOTO(rc, heap_push(&h, 0.0, (uint32_t)seed, 0), out);
    while (h.n > 0) {
      heap_item it = heap_pop(&h);
      uint32_t v = it.a;
      if (!(it.d < dist[v])) continue;
      dist[v] = it.d;
      g->region[v] = (uint32_t)k;
      for (uint32_t e = mg->off[v]; e < mg->off[v + 1]; e++) {
        double nd = it.d + mg->len[e];
        if (nd < dist[mg->adj[e]]) HFC_CHECK_GOTO(rc, heap_push(&h, nd, mg->adj[e], 0), out);
      }
    }
  }
  for (size_t i = 0; i < n; i++) g->region_dist[i] = (float)dist[i];
out:
  free(dist);
  free(h.items);
  return rc;
}

typedef struct pair_dist {
  uint32_t a, b;
  double d;
} pair_dist;

static int cmp_pair(const void *x, const void *y) {
  const pair_dist *p = x, *q = y;
  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  if (p->b != q->b) return p->b < q->b ? -1 : 1;
  return p->d < q->d ? -1 : p->d > q->d;
}

/* Region adjacency (node edges) and radii, from the mesh edges between regions. */
static int build_edges(const mesh_graph *mg, const double *dist, hfc_embgraph *g) {
  size_t n = mg->n, np = 0;
  pair_dist *pairs = NULL;
  double *rad = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(pairs, (size_t)mg->off[n] + 1);
  HFC_NEW_ZEROED(g->edge_offsets, g->n_nodes + 1);
  HFC_NEW_ZEROED(rad, g->n_nodes);
  if (!pairs || !g->edge_offsets || !rad)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "embedded graph: out of memory");
  for (size_t u = 0; u < n; u++)
    for (uint32_t e = mg->off[u]; e < mg->off[u + 1]; e++) {
      uint32_t v = mg->adj[e];
      if (g->region[u] == g->region[v]) continue;
      pairs[np].a = g->region[u];
      pairs[np].b = g->region[v];
      pairs[np].d = dist[u] + mg->len[e] + dist[v];
      np++;
    }
  qsort(pairs, np, sizeof *pairs, cmp_pair);
  size_t nu = 0;
  for (size_t i = 0; i < np; i++)
    if (nu == 0 || pairs[nu - 1].a != pairs[i].a || pairs[nu - 1].b != pairs[i].b)
      pairs[nu++] = pairs[i]; /* sorted by d within a pair: the first is the shortest */
  HFC_NEW_ARRAY(g->edges, nu + 1);
  if (!g->edges) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "embedded graph: out of memory");
  for (size_t i = 0; i < nu; i++) {
    g->edges[i] = pairs[i].b;
    g->edge_offsets[pairs[i].a + 1]++;
    if (pairs[i].d > rad[pairs[i].a]) rad[pairs[i].a] = pairs[i].d;
  }
  for (size_t k = 0; k < g->n_nodes; k++) g->edge_offsets[k + 1] += g->edge_offsets[k];
  for (size_t k = 0; k < g->n_nodes; k++) {
    if (rad[k] <= 0) {
      /* a lone node: the extent of its own region */
      for (size_t i = 0; i < n; i++)
        if (g->region[i] == k && dist[i] > rad[k]) rad[k] = dist[i];
      if (rad[k] <= 0) rad[k] = 1.0;
    }
    g->radius[k] = (float)rad[k];
  }
out:
  free(pairs);
  free(rad);
  return rc;
}

/* Exact k-nearest-node Dijkstra (a vertex's j-th nearest node reaches it through vertices that
 * have that node among their own k nearest), then the Gaussian weights. */
static int build_weights(const mesh_graph *mg, hfc_embgraph *g) {
  size_t n = mg->n, k = g->n_vertex_nodes;
  uint8_t *cnt = NULL;
  double *kd = NULL;
  heap h = {0};
  int rc = 0;
  HFC_NEW_ZEROED(cnt, n);
  HFC_NEW_ARRAY(kd, n * k);
  if (!cnt || !kd) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "embedded graph: out of memory");
  for (size_t i = 0; i < n * k; i++) {
    g->vertex_nodes[i] = -1;
    g->vertex_weights[i] = 0.0f;
  }
  for (size_t j = 0; j < g->n_nodes; j++)
    HFC_CHECK_GOTO(rc, heap_push(&h, 0.0, (uint32_t)j, g->node_vertex[j]), out);
  /* items: a = node, b = vertex; ties in d go to the lower node, as in the FPS regions */
  while (h.n > 0) {
    heap_item it = heap_pop(&h);
    uint32_t node = it.a, v = it.b;
    if (cnt[v] >= k) continue;
    int dup = 0;
    for (size_t s = 0; s < cnt[v]; s++)
      if (g->vertex_nodes[v * k + s] == (int32_t)node) dup = 1;
    if (dup) continue;
    g->vertex_nodes[v * k + cnt[v]] = (int32_t)node;
    kd[v * k + cnt[v]] = it.d;
    cnt[v]++;
    for (uint32_t e = mg->off[v]; e < mg->off[v + 1]; e++) {
      uint32_t u = mg->adj[e];
      if (cnt[u] < k) HFC_CHECK_GOTO(rc, heap_push(&h, it.d + mg->len[e], node, u), out);
    }
  }
  const double Q = 16777216.0; /* 2^24: multiples of it below 1 are exact floats */
  for (size_t v = 0; v < n; v++) {
    double lw[MAX_SLOTS], w[MAX_SLOTS], mx = -INFINITY, sum = 0;
    size_t c = cnt[v];
    if (c == 0) HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "embedded graph: vertex %zu unreached", v);
    for (size_t s = 0; s < c; s++) {
      double r = g->radius[g->vertex_nodes[v * k + s]];
      lw[s] = -kd[v * k + s] * kd[v * k + s] / (2 * r * r);
      if (lw[s] > mx) mx = lw[s];
    }
    for (size_t s = 0; s < c; s++) sum += (w[s] = exp(lw[s] - mx));
    size_t big = 0;
    for (size_t s = 1; s < c; s++)
      if (w[s] > w[big]) big = s;
    double qsum = 0;
    for (size_t s = 0; s < c; s++) {
      if (s == big) continue;
      w[s] = floor(w[s] / sum * Q + 0.5);
      qsum += w[s];
    }
    w[big] = Q - qsum;
    /* compact: drop the slots that quantised to 0, keep nearest-first order */
    int32_t nodes[MAX_SLOTS];
    size_t o = 0;
    for (size_t s = 0; s < c; s++) nodes[s] = g->vertex_nodes[v * k + s];
    for (size_t s = 0; s < k; s++) {
      g->vertex_nodes[v * k + s] = -1;
      g->vertex_weights[v * k + s] = 0.0f;
    }
    for (size_t s = 0; s < c; s++) {
      if (w[s] <= 0) continue;
      g->vertex_nodes[v * k + o] = nodes[s];
      g->vertex_weights[v * k + o] = (float)(w[s] / Q);
      o++;
    }
  }
out:
  free(cnt);
  free(kd);
  free(h.items);
  return rc;
}

int hfc_embgraph_build(const hfc_mesh *m, const hfc_embgraph_opts *opts, const char *label,
                       hfc_embgraph **out) {
  hfc_embgraph_opts o;
  mesh_graph mg = {0};
  hfc_embgraph *g = NULL;
  double *dist = NULL;
  int rc = 0;
  *out = NULL;
  if (!label) label = "mesh";
  if (opts)
    o = *opts;
  else
    hfc_embgraph_opts_default(&o);
  size_t n = m->n_vertices;
  HFC_RETURN_ERROR_IF(n == 0 || m->n_faces == 0, HFC_EINVAL, "%s: mesh has no faces", label);
  if (o.n_nodes == 0) o.n_nodes = (size_t)floor((double)n / 8.0 + 0.5) ? (size_t)floor((double)n / 8.0 + 0.5) : 1;
  HFC_FORWARD_IF_ERROR(hfc_embgraph_opts_check(&o, n));
  if (o.n_vertex_nodes > o.n_nodes) o.n_vertex_nodes = o.n_nodes;
  size_t nc = 0, largest = 0;
  uint32_t *lab = NULL;
  HFC_NEW_ARRAY(lab, n);
  if (!lab) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  rc = hfc_embgraph_components(m, lab, &nc, &largest);
  if (rc == 0 && nc > 1) {
    size_t cl = 0;
    for (size_t i = 0; i < n; i++) cl += lab[i] == largest;
    rc = hfc_error_set(HFC_EINVAL,
                       "%s: mesh has %zu connected components (largest %zu of %zu vertices; "
                       "unused vertices count as components); keep the largest first",
                       label, nc, cl, n);
  }
  free(lab);
  if (rc < 0) return rc;

  HFC_CHECK_GOTO(rc, mesh_graph_build(m, &mg), out);
  HFC_NEW_ZEROED(g, 1);
  if (!g) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  g->n_vertices = n;
  g->n_nodes = o.n_nodes;
  g->n_vertex_nodes = o.n_vertex_nodes;
  HFC_NEW_ARRAY(g->node_vertex, g->n_nodes);
  HFC_NEW_ARRAY(g->nodes, 3 * g->n_nodes);
  HFC_NEW_ARRAY(g->radius, g->n_nodes);
  HFC_NEW_ARRAY(g->region, n);
  HFC_NEW_ARRAY(g->region_dist, n);
  HFC_NEW_ARRAY(g->vertex_nodes, n * g->n_vertex_nodes);
  HFC_NEW_ARRAY(g->vertex_weights, n * g->n_vertex_nodes);
  HFC_NEW_ARRAY(dist, n);
  if (!g->node_vertex || !g->nodes || !g->radius || !g->region || !g->region_dist ||
      !g->vertex_nodes || !g->vertex_weights || !dist)
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  HFC_CHECK_GOTO(rc, sample_nodes(m, &mg, g), out);
  for (size_t k = 0; k < g->n_nodes; k++)
    for (int c = 0; c < 3; c++) g->nodes[3 * k + c] = m->positions[3 * g->node_vertex[k] + c];
  /* region distances again in double for the edge radii (the float copy is for the caller) */
  for (size_t i = 0; i < n; i++) dist[i] = g->region_dist[i];
  HFC_CHECK_GOTO(rc, build_edges(&mg, dist, g), out);
  HFC_CHECK_GOTO(rc, build_weights(&mg, g), out);
  *out = g;
  g = NULL;
out:
  mesh_graph_free(&mg);
  hfc_embgraph_free(g);
  free(dist);
  return rc;
}

int hfc_embgraph_to_character(const hfc_embgraph *g, hfc_character *c) {
  HFC_RETURN_ERROR_IF(!c->mesh || c->mesh->n_vertices != g->n_vertices, HFC_EMISMATCH,
                      "embedded graph: built for %zu vertices, but the character has %zu",
                      g->n_vertices, c->mesh ? c->mesh->n_vertices : (size_t)0);
  size_t K = g->n_nodes, ne = g->edge_offsets[K], ns = g->n_vertices * g->n_vertex_nodes;
  float *nodes = hfc_malloc_array(3 * K, sizeof *nodes);
  float *rad = hfc_malloc_array(K, sizeof *rad);
  uint32_t *off = hfc_malloc_array(K + 1, sizeof *off);
  uint32_t *edges = hfc_malloc_array(ne ? ne : 1, sizeof *edges);
  int32_t *vn = hfc_malloc_array(ns, sizeof *vn);
  float *vw = hfc_malloc_array(ns, sizeof *vw);
  if (!nodes || !rad || !off || !edges || !vn || !vw) {
    free(nodes);
    free(rad);
    free(off);
    free(edges);
    free(vn);
    free(vw);
    return hfc_error_set(HFC_ENOMEM, "embedded graph: out of memory");
  }
  memcpy(nodes, g->nodes, 3 * K * sizeof *nodes);
  memcpy(rad, g->radius, K * sizeof *rad);
  memcpy(off, g->edge_offsets, (K + 1) * sizeof *off);
  if (ne) memcpy(edges, g->edges, ne * sizeof *edges);
  memcpy(vn, g->vertex_nodes, ns * sizeof *vn);
  memcpy(vw, g->vertex_weights, ns * sizeof *vw);
  free(c->graph_nodes);
  free(c->graph_radius);
  free(c->graph_edge_offsets);
  free(c->graph_edges);
  free(c->vertex_nodes);
  free(c->vertex_node_weights);
  c->n_nodes = K;
  c->graph_nodes = nodes;
  c->graph_radius = rad;
  c->graph_edge_offsets = off;
  c->graph_edges = edges;
  c->n_vertex_nodes = g->n_vertex_nodes;
  c->vertex_nodes = vn;
  c->vertex_node_weights = vw;
  return 0;
}

static int stats_raw(size_t n_vertices, size_t K, const float *nodes, const float *radius,
                     const uint32_t *off, const uint32_t *edges, size_t slots,
                     const int32_t *vn, const float *vw, hfc_embgraph_stats *st) {
  memset(st, 0, sizeof *st);
  st->n_nodes = K;
  if (K == 0) return 0;
  uint32_t *comp = NULL, *stack = NULL;
  HFC_NEW_ARRAY(comp, K);
  HFC_NEW_ARRAY(stack, K);
  if (!comp || !stack) {
    free(comp);
    free(stack);
    return hfc_error_set(HFC_ENOMEM, "embedded graph stats: out of memory");
  }
  for (size_t k = 0; k < K; k++) comp[k] = UINT32_MAX;
  for (size_t k = 0; k < K; k++) {
    if (comp[k] != UINT32_MAX) continue;
    size_t top = 0;
    stack[top++] = (uint32_t)k;
    comp[k] = (uint32_t)st->n_graph_components;
    while (top) {
      uint32_t a = stack[--top];
      for (uint32_t e = off[a]; e < off[a + 1]; e++)
        if (comp[edges[e]] == UINT32_MAX) {
          comp[edges[e]] = comp[a];
          stack[top++] = edges[e];
        }
    }
    st->n_graph_components++;
  }
  free(comp);
  free(stack);
  for (size_t v = 0; v < n_vertices; v++) {
    double s = 0;
    int used = 0;
    for (size_t j = 0; j < slots; j++)
      if (vn[v * slots + j] >= 0 && vw[v * slots + j] > 0) {
        s += vw[v * slots + j];
        used = 1;
      }
    if (!used) st->n_uncovered++;
    if (fabs(s - 1) > st->max_weight_error) st->max_weight_error = fabs(s - 1);
  }
  double rs = 0;
  for (size_t k = 0; k < K; k++) {
    double best = INFINITY;
    for (size_t j = 0; j < K; j++) {
      if (j == k) continue;
      double d = 0;
      for (int c = 0; c < 3; c++)
        d += ((double)nodes[3 * k + c] - nodes[3 * j + c]) * ((double)nodes[3 * k + c] - nodes[3 * j + c]);
      if (d < best) best = d;
    }
    if (K > 1) {
      double ratio = sqrt(best) / radius[k];
      if (ratio > st->max_nn_ratio) st->max_nn_ratio = ratio;
    }
    rs += radius[k];
  }
  st->mean_radius = rs / (double)K;
  st->mean_degree = (double)off[K] / (double)K;
  return 0;
}

int hfc_embgraph_stats_compute(const hfc_embgraph *g, hfc_embgraph_stats *out) {
  return stats_raw(g->n_vertices, g->n_nodes, g->nodes, g->radius, g->edge_offsets, g->edges,
                   g->n_vertex_nodes, g->vertex_nodes, g->vertex_weights, out);
}

int hfc_embgraph_stats_character(const hfc_character *c, hfc_embgraph_stats *out) {
  HFC_RETURN_ERROR_IF(!c->mesh, HFC_EINVAL, "embedded graph stats: character has no mesh");
  return stats_raw(c->mesh->n_vertices, c->n_nodes, c->graph_nodes, c->graph_radius,
                   c->graph_edge_offsets, c->graph_edges, c->n_vertex_nodes, c->vertex_nodes,
                   c->vertex_node_weights, out);
}
