#include "rig/hfc_boneheat.h"

#include <cholmod.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "rig/hfc_meshbvh.h"

#define MAX_TIED 8
#define MAX_TOP_K 32
/* Crossings in the first (and last) 5% of the way from a vertex to its bone are ignored: in a
 * crease (armpit, between the fingers) the segment grazes the neighbouring triangles as it
 * leaves the surface, which is not occlusion. */
#define VIS_SKIP 0.05

void hfc_boneheat_opts_default(hfc_boneheat_opts *o) {
  o->heat = 1.0;
  o->top_k = 4;
  o->tie = 1e-3;
  o->visibility = 1;
}

int hfc_boneheat_opts_check(const hfc_boneheat_opts *o) {
  HFC_RETURN_ERROR_IF(!(o->heat > 0.0 && isfinite(o->heat)), HFC_EINVAL,
                      "bone heat: heat constant %g must be positive", o->heat);
  HFC_RETURN_ERROR_IF(o->top_k < 1 || o->top_k > MAX_TOP_K, HFC_EINVAL,
                      "bone heat: top-k %d outside 1..%d", o->top_k, MAX_TOP_K);
  HFC_RETURN_ERROR_IF(!(o->tie >= 0.0 && o->tie < 1.0), HFC_EINVAL,
                      "bone heat: tie %g outside [0, 1)", o->tie);
  return HFC_OK;
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ------------------------------------------------------------------------------------------ */
/* Bones */

int hfc_boneheat_bones(const hfc_skeleton *s, const double *tails, const hfc_mesh *mesh,
                       hfc_bone **bones, size_t *n_bones) {
  *bones = NULL;
  *n_bones = 0;
  size_t nj = s->n_joints;
  HFC_RETURN_ERROR_IF(nj == 0, HFC_EINVAL, "bone heat: skeleton has no joints");
  int rc = HFC_OK;
  double *B = NULL;
  hfc_bone *out = NULL;
  size_t *n_children = NULL;
  hfc_meshbvh *bvh = NULL;
  HFC_NEW_ARRAY(B, 16 * nj);
  HFC_NEW_ZEROED(n_children, nj);
  /* At most one bone per child plus one per joint. */
  HFC_NEW_ARRAY(out, 2 * nj);
  if (!B || !n_children || !out) {
    rc = HFC_ENOMEM;
    goto out;
  }
  hfc_skeleton_rest_world(s, B);
  for (size_t j = 1; j < nj; j++) n_children[s->parents[j]]++;
  if (mesh && mesh->n_faces) HFC_CHECK_GOTO(rc, hfc_meshbvh_from_mesh(mesh, "mesh", &bvh), out);
  size_t n = 0;
#define ORIGIN(j, k) B[16 * (size_t)(j) + 4 * (k) + 3]
  for (size_t j = 0; j < nj; j++) {
    double head[3] = {ORIGIN(j, 0), ORIGIN(j, 1), ORIGIN(j, 2)};
    if (tails && !isnan(tails[3 * j])) {
      hfc_bone *b = &out[n++];
      memcpy(b->head, head, sizeof head);
      memcpy(b->tail, tails + 3 * j, sizeof b->tail);
      b->joint = (int32_t)j;
      continue;
    }
    if (n_children[j]) {
      for (size_t c = j + 1; c < nj; c++) {
        if (s->parents[c] != (int32_t)j) continue;
        hfc_bone *b = &out[n++];
        memcpy(b->head, head, sizeof head);
        for (int k = 0; k < 3; k++) b->tail[k] = ORIGIN(c, k);
        b->joint = (int32_t)j;
      }
      continue;
    }
    /* A leaf: continue the parent's direction into the mesh. */
    hfc_bone *b = &out[n++];
    memcpy(b->head, head, sizeof head);
    memcpy(b->tail, head, sizeof head);
    b->joint = (int32_t)j;
    if (s->parents[j] < 0) continue;
    int32_t p = s->parents[j];
    double d[3] = {head[0] - ORIGIN(p, 0), head[1] - ORIGIN(p, 1), head[2] - ORIGIN(p, 2)};
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(len > 0.0)) continue;
    for (int k = 0; k < 3; k++) d[k] /= len;
    double reach = 0.5 * len;
    if (bvh) {
      /* The nearest crossing along the ray, by bisection on "does the segment hit". */
      double far = 100.0 * len, e[3];
      for (int k = 0; k < 3; k++) e[k] = head[k] + far * d[k];
      if (hfc_meshbvh_segment_hits(bvh, head, e, 0.0, UINT32_MAX)) {
        double lo = 0.0, hi = far;
        for (int it = 0; it < 40; it++) {
          double mid = 0.5 * (lo + hi);
          for (int k = 0; k < 3; k++) e[k] = head[k] + mid * d[k];
          if (hfc_meshbvh_segment_hits(bvh, head, e, 0.0, UINT32_MAX))
            hi = mid;
          else
            lo = mid;
        }
        reach = 0.9 * hi;
      }
    }
    for (int k = 0; k < 3; k++) b->tail[k] = head[k] + reach * d[k];
  }
#undef ORIGIN
  *bones = out;
  *n_bones = n;
  out = NULL;
out:
  free(B);
  free(n_children);
  free(out);
  hfc_meshbvh_free(bvh);
  return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* Laplacian */

typedef struct edge_w {
  uint32_t a, b; /* a < b */
  double w;
} edge_w;

static int cmp_edge(const void *x, const void *y) {
  const edge_w *e = x, *f = y;
  if (e->a != f->a) return e->a < f->a ? -1 : 1;
  if (e->b != f->b) return e->b < f->b ? -1 : 1;
  return 0;
}

/* cot of the angle at p between p->q and p->r. */
static double cot_at(const float *P, uint32_t p, uint32_t q, uint32_t r) {
  double u[3], v[3];
  for (int k = 0; k < 3; k++) {
    u[k] = (double)P[3 * (size_t)q + k] - P[3 * (size_t)p + k];
    v[k] = (double)P[3 * (size_t)r + k] - P[3 * (size_t)p + k];
  }
  double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
  double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2],
         cz = u[0] * v[1] - u[1] * v[0];
  double lu = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  double lv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(lu > 0.0 && lv > 0.0)) return 0.0;
  double cosv = dot / (lu * lv), sinv = sqrt(cx * cx + cy * cy + cz * cz) / (lu * lv);
  if (sinv < 1e-8) return 0.0; /* degenerate: the triangle has no area to weigh */
  return cosv / sinv;
}

int hfc_boneheat_laplacian(const hfc_mesh *mesh, uint32_t **row_offsets, uint32_t **cols,
                           double **vals, double **areas, size_t *n_clamped) {
  *row_offsets = NULL, *cols = NULL, *vals = NULL, *areas = NULL;
  if (n_clamped) *n_clamped = 0;
  size_t nv = mesh->n_vertices;
  const float *P = mesh->positions;
  uint32_t *tris = NULL, *off = NULL, *col = NULL;
  edge_w *e = NULL;
  double *val = NULL, *area = NULL;
  size_t nt = 0;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, hfc_meshbvh_triangles(mesh, "mesh", &tris, &nt), out);
  HFC_NEW_ARRAY(e, 3 * nt);
  HFC_NEW_ZEROED(area, nv);
  HFC_NEW_ZEROED(off, nv + 1);
  if (!e || !area || !off) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t t = 0; t < nt; t++) {
    const uint32_t *v = tris + 3 * t;
    for (int c = 0; c < 3; c++) {
      uint32_t p = v[c], q = v[(c + 1) % 3], r = v[(c + 2) % 3];
      edge_w *x = &e[3 * t + (size_t)c];
      x->a = q < r ? q : r;
      x->b = q < r ? r : q;
      x->w = 0.5 * cot_at(P, p, q, r);
    }
    double u[3], w[3];
    for (int k = 0; k < 3; k++) {
      u[k] = (double)P[3 * (size_t)v[1] + k] - P[3 * (size_t)v[0] + k];
      w[k] = (double)P[3 * (size_t)v[2] + k] - P[3 * (size_t)v[0] + k];
    }
    double cx = u[1] * w[2] - u[2] * w[1], cy = u[2] * w[0] - u[0] * w[2],
           cz = u[0] * w[1] - u[1] * w[0];
    double a3 = 0.5 * sqrt(cx * cx + cy * cy + cz * cz) / 3.0;
    for (int c = 0; c < 3; c++) area[v[c]] += a3;
  }
  qsort(e, 3 * nt, sizeof *e, cmp_edge);
  /* Merge duplicates (the two triangles of an edge) in place. Edges a == b (a degenerate face
   * repeating a vertex) carry no coupling and are dropped. */
  size_t ne = 0;
  for (size_t i = 0; i < 3 * nt; i++) {
    if (e[i].a == e[i].b) continue;
    if (ne && e[ne - 1].a == e[i].a && e[ne - 1].b == e[i].b)
      e[ne - 1].w += e[i].w;
    else
      e[ne++] = e[i];
  }
  size_t clamped = 0;
  for (size_t i = 0; i < ne; i++)
    if (e[i].w < 0.0) e[i].w = 0.0, clamped++;
  for (size_t i = 0; i < ne; i++) off[e[i].a + 1]++, off[e[i].b + 1]++;
  for (size_t i = 0; i < nv; i++) off[i + 1] += off[i] + 1; /* + the diagonal */
  HFC_NEW_ARRAY(col, off[nv]);
  HFC_NEW_ZEROED(val, off[nv]);
  uint32_t *fill = NULL;
  HFC_NEW_ARRAY(fill, nv);
  if (!col || !val || !fill) {
    free(fill);
    rc = HFC_ENOMEM;
    goto out;
  }
  /* Edges are sorted by (a, b): row a receives its upper entries in order, row b its lower
   * entries in order of a; place the lower ones first, then the diagonal, then the upper. */
  size_t *n_lower = NULL;
  HFC_NEW_ZEROED(n_lower, nv);
  if (!n_lower) {
    free(fill);
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t i = 0; i < ne; i++) n_lower[e[i].b]++;
  for (size_t i = 0; i < nv; i++) {
    fill[i] = off[i];
    col[off[i] + n_lower[i]] = (uint32_t)i; /* diagonal slot */
  }
  for (size_t i = 0; i < ne; i++) {
    uint32_t a = e[i].a, b = e[i].b;
    /* Lower entry of row b (column a < b). */
    col[fill[b]] = a;
    val[fill[b]] = -e[i].w;
    fill[b]++;
    val[off[b] + n_lower[b]] += e[i].w;
    val[off[a] + n_lower[a]] += e[i].w;
  }
  for (size_t i = 0; i < nv; i++) fill[i] = off[i] + (uint32_t)n_lower[i] + 1;
  for (size_t i = 0; i < ne; i++) {
    uint32_t a = e[i].a, b = e[i].b;
    col[fill[a]] = b;
    val[fill[a]] = -e[i].w;
    fill[a]++;
  }
  free(fill);
  free(n_lower);
  if (n_clamped) *n_clamped = clamped;
  *row_offsets = off, *cols = col, *vals = val, *areas = area;
  off = NULL, col = NULL, val = NULL, area = NULL;
out:
  free(tris);
  free(e);
  free(off);
  free(col);
  free(val);
  free(area);
  return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* Heat */

/* Squared distance from x to segment a-b and the nearest point q. */
static double seg_dist2(const double x[3], const double a[3], const double b[3], double q[3]) {
  double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  double t = 0.0;
  if (dd > 0.0) {
    t = ((x[0] - a[0]) * d[0] + (x[1] - a[1]) * d[1] + (x[2] - a[2]) * d[2]) / dd;
    if (t < 0.0) t = 0.0;
    if (t > 1.0) t = 1.0;
  }
  double s = 0.0;
  for (int k = 0; k < 3; k++) {
    q[k] = a[k] + t * d[k];
    s += (x[k] - q[k]) * (x[k] - q[k]);
  }
  return s;
}

typedef struct vertex_heat {
  double h;                /* H_ii */
  int32_t cols[MAX_TIED];  /* right-hand-side columns of the tied joints */
  int n_cols;
  int32_t nearest_col;     /* column of the nearest bone, visible or not (fallback) */
} vertex_heat;

/* Heat of one vertex; scratch [n_bones] doubles. */
static void heat_of_vertex(const float *P, size_t i, const hfc_bone *bones, size_t n_bones,
                           const int32_t *joint_col, const hfc_meshbvh *bvh,
                           const hfc_boneheat_opts *o, double *dist2, double (*near)[3],
                           uint8_t *tried, vertex_heat *out) {
  double x[3] = {P[3 * i], P[3 * i + 1], P[3 * i + 2]};
  size_t best_any = 0;
  for (size_t b = 0; b < n_bones; b++) {
    dist2[b] = seg_dist2(x, bones[b].head, bones[b].tail, near[b]);
    tried[b] = 0;
    if (dist2[b] < dist2[best_any]) best_any = b;
  }
  out->nearest_col = joint_col[bones[best_any].joint];
  out->n_cols = 0;
  out->h = 0.0;
  /* Nearest visible bone: try bones in increasing distance until one is visible. */
  double dmin2 = -1.0;
  for (size_t tries = 0; tries < n_bones; tries++) {
    size_t bb = SIZE_MAX;
    for (size_t b = 0; b < n_bones; b++)
      if (!tried[b] && (bb == SIZE_MAX || dist2[b] < dist2[bb])) bb = b;
    tried[bb] = 1;
    if (!o->visibility || !hfc_meshbvh_segment_hits(bvh, x, near[bb], VIS_SKIP, (uint32_t)i)) {
      dmin2 = dist2[bb];
      tried[bb] = 2;
      break;
    }
  }
  if (dmin2 < 0.0) return;
  double lim2 = dmin2 * (1.0 + o->tie) * (1.0 + o->tie);
  for (size_t b = 0; b < n_bones; b++) {
    if (dist2[b] > lim2) continue;
    if (tried[b] != 2 && o->visibility) {
      if (tried[b] == 1) continue; /* tested and hidden */
      if (hfc_meshbvh_segment_hits(bvh, x, near[b], VIS_SKIP, (uint32_t)i)) continue;
    }
    int32_t c = joint_col[bones[b].joint];
    int dup = 0;
    for (int k = 0; k < out->n_cols; k++) dup |= out->cols[k] == c;
    if (!dup && out->n_cols < MAX_TIED) out->cols[out->n_cols++] = c;
  }
  /* A vertex on a bone (d = 0) takes that bone fully; 1e-12 of the squared size keeps H finite. */
  out->h = o->heat / (dmin2 > 1e-24 ? dmin2 : 1e-24);
}

int hfc_boneheat_weights(const hfc_mesh *mesh, const hfc_bone *bones, size_t n_bones,
                         size_t n_joints, const hfc_boneheat_opts *opts, size_t *n_influences,
                         int32_t **joints_out, float **weights_out, hfc_boneheat_stats *stats) {
  *n_influences = 0, *joints_out = NULL, *weights_out = NULL;
  hfc_boneheat_opts o;
  if (opts)
    o = *opts;
  else
    hfc_boneheat_opts_default(&o);
  HFC_FORWARD_IF_ERROR(hfc_boneheat_opts_check(&o));
  HFC_RETURN_ERROR_IF(n_bones == 0, HFC_EINVAL, "bone heat: no bones");
  for (size_t b = 0; b < n_bones; b++)
    HFC_RETURN_ERROR_IF(bones[b].joint < 0 || (size_t)bones[b].joint >= n_joints, HFC_ERANGE,
                        "bone heat: bone %zu has joint %d out of range (%zu joints)", b,
                        bones[b].joint, n_joints);
  size_t nv = mesh->n_vertices;
  HFC_RETURN_ERROR_IF(nv == 0, HFC_EINVAL, "bone heat: mesh has no vertices");
  hfc_boneheat_stats st = {0};
  st.n_vertices = nv;
  int rc = HFC_OK;
  uint32_t *off = NULL, *col = NULL;
  double *val = NULL, *area = NULL;
  int32_t *joint_col = NULL, *col_joint = NULL, *sj = NULL;
  vertex_heat *vh = NULL;
  hfc_meshbvh *bvh = NULL;
  float *sw = NULL;
  cholmod_common cc;
  int cc_started = 0;
  cholmod_sparse *A = NULL;
  cholmod_factor *L = NULL;
  cholmod_dense *Bm = NULL, *X = NULL;
  int oom = 0;

  HFC_CHECK_GOTO(rc, hfc_boneheat_laplacian(mesh, &off, &col, &val, &area, &st.n_clamped_edges),
                 out);
  HFC_NEW_ARRAY(joint_col, n_joints);
  HFC_NEW_ARRAY(col_joint, n_joints);
  HFC_NEW_ARRAY(vh, nv);
  if (!joint_col || !col_joint || !vh) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (size_t j = 0; j < n_joints; j++) joint_col[j] = -1;
  size_t n_cols = 0;
  for (size_t b = 0; b < n_bones; b++)
    if (joint_col[bones[b].joint] < 0) joint_col[bones[b].joint] = -2;
  for (size_t j = 0; j < n_joints; j++)
    if (joint_col[j] == -2) {
      joint_col[j] = (int32_t)n_cols;
      col_joint[n_cols++] = (int32_t)j;
    }
  st.n_solved_joints = n_cols;
  if (o.visibility) HFC_CHECK_GOTO(rc, hfc_meshbvh_from_mesh(mesh, "mesh", &bvh), out);

  double t0 = now_s();
#pragma omp parallel
  {
    double *dist2 = hfc_malloc_array(n_bones, sizeof *dist2);
    double(*near)[3] = hfc_malloc_array(n_bones, sizeof *near);
    uint8_t *tried = hfc_malloc_array(n_bones, 1);
    if (!dist2 || !near || !tried) {
#pragma omp atomic write
      oom = 1;
    } else {
#pragma omp for schedule(dynamic, 256)
      for (size_t i = 0; i < nv; i++)
        heat_of_vertex(mesh->positions, i, bones, n_bones, joint_col, bvh, &o, dist2, near, tried,
                       &vh[i]);
    }
    free(dist2);
    free(near);
    free(tried);
  }
  if (oom) {
    rc = hfc_error_set(HFC_ENOMEM, "bone heat: out of memory");
    goto out;
  }
  st.seconds_visibility = now_s() - t0;
  for (size_t i = 0; i < nv; i++) st.n_invisible += vh[i].n_cols == 0;

  /* CHOLMOD: lower triangle in CSC == upper triangle of our symmetric CSR rows. */
  t0 = now_s();
  cholmod_start(&cc);
  cc_started = 1;
  cc.print = 0;
  cc.error_handler = NULL;
  size_t nnz_up = 0;
  for (size_t i = 0; i < nv; i++)
    for (uint32_t k = off[i]; k < off[i + 1]; k++) nnz_up += col[k] >= i;
  A = cholmod_allocate_sparse(nv, nv, nnz_up, 1, 1, -1, CHOLMOD_REAL, &cc);
  if (!A) {
    rc = hfc_error_set(HFC_ENOMEM, "bone heat: out of memory for a %zu x %zu matrix", nv, nv);
    goto out;
  }
  {
    int *Ap = A->p, *Ai = A->i;
    double *Ax = A->x;
    double max_diag = 0.0;
    for (size_t i = 0; i < nv; i++)
      for (uint32_t k = off[i]; k < off[i + 1]; k++)
        if (col[k] == i && val[k] > max_diag) max_diag = val[k];
    /* A tiny ridge keeps a component that sees no bone factorisable; its weights come out ~0
     * and the nearest-bone fallback below takes over. */
    double ridge = 1e-10 * (max_diag > 0.0 ? max_diag : 1.0);
    size_t p = 0;
    for (size_t i = 0; i < nv; i++) {
      Ap[i] = (int)p;
      for (uint32_t k = off[i]; k < off[i + 1]; k++) {
        if (col[k] < i) continue;
        Ai[p] = (int)col[k];
        Ax[p] = val[k] + (col[k] == i ? area[i] * vh[i].h + ridge : 0.0);
        p++;
      }
    }
    Ap[nv] = (int)p;
  }
  L = cholmod_analyze(A, &cc);
  if (!L || cc.status < 0) {
    rc = hfc_error_set(HFC_EINTERNAL, "bone heat: CHOLMOD analysis failed (status %d)", cc.status);
    goto out;
  }
  if (!cholmod_factorize(A, L, &cc) || cc.status != CHOLMOD_OK) {
    rc = hfc_error_set(HFC_EINTERNAL,
                       "bone heat: CHOLMOD could not factorise the heat system (status %d)",
                       cc.status);
    goto out;
  }
  st.seconds_factor = now_s() - t0;
  t0 = now_s();
  Bm = cholmod_zeros(nv, n_cols, CHOLMOD_REAL, &cc);
  if (!Bm) {
    rc = hfc_error_set(HFC_ENOMEM, "bone heat: out of memory for %zu right-hand sides", n_cols);
    goto out;
  }
  {
    double *bx = Bm->x;
    for (size_t i = 0; i < nv; i++) {
      if (!vh[i].n_cols) continue;
      double share = area[i] * vh[i].h / vh[i].n_cols;
      for (int k = 0; k < vh[i].n_cols; k++) bx[(size_t)vh[i].cols[k] * nv + i] += share;
    }
  }
  X = cholmod_solve(CHOLMOD_A, L, Bm, &cc);
  if (!X) {
    rc = hfc_error_set(HFC_EINTERNAL, "bone heat: CHOLMOD solve failed (status %d)", cc.status);
    goto out;
  }
  st.seconds_solve = now_s() - t0;

  size_t K = (size_t)o.top_k < n_cols ? (size_t)o.top_k : n_cols;
  HFC_NEW_ARRAY(sj, nv * K);
  HFC_NEW_ARRAY(sw, nv * K);
  if (!sj || !sw) {
    rc = HFC_ENOMEM;
    goto out;
  }
  {
    const double *x = X->x;
    for (size_t i = 0; i < nv; i++) {
      int32_t bj[MAX_TOP_K];
      double bw[MAX_TOP_K];
      size_t nk = 0;
      for (size_t c = 0; c < n_cols; c++) {
        double w = x[c * nv + i];
        if (!(w > 0.0)) continue;
        if (w > 1.0) w = 1.0;
        int32_t j = col_joint[c];
        /* Insertion into the sorted top list (descending weight, ascending joint on ties:
         * columns come in joint order, so a later equal weight goes after). */
        size_t pos = nk;
        while (pos > 0 && bw[pos - 1] < w) pos--;
        if (pos >= K) continue;
        size_t last = nk < K ? nk : K - 1;
        for (size_t m = last; m > pos; m--) bw[m] = bw[m - 1], bj[m] = bj[m - 1];
        bw[pos] = w;
        bj[pos] = j;
        if (nk < K) nk++;
      }
      double sum = 0.0;
      for (size_t k = 0; k < nk; k++) sum += bw[k];
      /* Weights below 1e-6 of the total are noise of the solve: drop them. */
      size_t keep = 0;
      for (size_t k = 0; k < nk; k++)
        if (bw[k] > 1e-6 * sum) keep = k + 1;
      nk = keep;
      sum = 0.0;
      for (size_t k = 0; k < nk; k++) sum += bw[k];
      if (nk == 0 || !(sum > 0.0)) {
        nk = 1;
        bj[0] = col_joint[vh[i].nearest_col];
        bw[0] = 1.0;
        sum = 1.0;
      }
      for (size_t k = 0; k < K; k++) {
        sj[i * K + k] = k < nk ? bj[k] : -1;
        sw[i * K + k] = k < nk ? (float)(bw[k] / sum) : 0.0f;
      }
    }
  }
  *n_influences = K;
  *joints_out = sj, *weights_out = sw;
  sj = NULL, sw = NULL;
  if (stats) *stats = st;
out:
  if (cc_started) {
    cholmod_free_sparse(&A, &cc);
    cholmod_free_factor(&L, &cc);
    cholmod_free_dense(&Bm, &cc);
    cholmod_free_dense(&X, &cc);
    cholmod_finish(&cc);
  }
  free(off);
  free(col);
  free(val);
  free(area);
  free(joint_col);
  free(col_joint);
  free(vh);
  free(sj);
  free(sw);
  hfc_meshbvh_free(bvh);
  return rc;
}
