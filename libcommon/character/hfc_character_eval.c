/* The full character map C(theta, alpha, t, A, T, d; beta) and its reverse mode
 * (hfc_character_eval.h).
 *
 * Forward: FK (serial, n_joints), joint dual quaternions, node rotations, blendshapes (serial
 * scatter over the sparse deltas), then one parallel pass over fixed blocks of vertices doing
 * embedded deformation, displacement and skinning per block while it is in cache.
 *
 * Reverse, without per-thread accumulators: a parallel pass over vertex blocks computes the
 * per-vertex gradients (by the skinning input, by the DQS blend, by the blendshaped position);
 * then the per-joint, per-node and per-shape sums are *gathered* in parallel over joints, nodes
 * and shapes through inverse tables (the slots of each joint / node in vertex order) built at
 * create. Each sum is thus computed by one thread in a fixed order: deterministic results for
 * any thread count. */
#include "character/hfc_character_eval.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_deform.h"
#include "character/hfc_fk.h"
#include "character/hfc_skinning.h"
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

/* Vertices per parallel work item: large enough to amortise scheduling, small enough that a
 * block's working set stays in L1/L2. */
#define BLOCK 256
/* Below this many multiply-adds a loop runs on the calling thread: a parallel region costs
 * microseconds, and far more when the machine is oversubscribed and a team member is
 * descheduled at a barrier (small characters are evaluated thousands of times). */
#define PARALLEL_MIN_WORK 32768

struct hfc_character_eval {
  const hfc_character *c; /* borrowed */
  hfc_skinning_mode mode;
  size_t nv, nj, n_inf, nn, n_slots, nl, nb, n_blocks;
  hfc_fk *fk;
  double *x0;     /* [3 nv] canonical positions */
  double *skin_w; /* [nv n_inf] renormalised */
  double *node_w; /* [nv n_slots] renormalised */
  double *g;      /* [3 nn] node positions */
  /* Inverse tables: the slots e = i * width + s of each joint / node in vertex order, with
   * their vertex i and weight beside them (an integer division per slot would cost more than
   * the arithmetic it feeds). */
  uint32_t *joint_offsets, *joint_slots, *joint_verts;
  uint32_t *node_offsets, *node_verts; /* nodes need no slot index */
  double *joint_w, *node_w_inv;
  /* Forward state. */
  int have_run;
  double *x1;        /* [3 nv] blendshaped positions (when blendshapes are active) */
  const double *x1c; /* x1 or x0 */
  double *x3, *Y;    /* [3 nv] */
  double *A, *R, *N; /* [3 nn], [9 nn], [12 nn] node rotations and affines */
  double *Q;         /* [8 nj] joint dual quaternions (DQS) */
  double *blend;     /* [8 nv] per-vertex blends (DQS) */
  int8_t *signs;     /* [nv n_inf] antipodality signs (DQS) */
  double *lm;        /* [3 nl] */
  /* Reverse workspace. */
  double *g3, *g1, *db; /* [3 nv], [3 nv], [8 nv] */
  double *dM, *dG, *dQ; /* [16 nj], [16 nj], [8 nj] */
};

void hfc_character_eval_free(hfc_character_eval *ev) {
  if (!ev) return;
  hfc_fk_free(ev->fk);
  free(ev->x0);
  free(ev->skin_w);
  free(ev->node_w);
  free(ev->g);
  free(ev->joint_offsets);
  free(ev->joint_slots);
  free(ev->node_offsets);
  free(ev->joint_verts);
  free(ev->node_verts);
  free(ev->joint_w);
  free(ev->node_w_inv);
  free(ev->x1);
  free(ev->x3);
  free(ev->Y);
  free(ev->A);
  free(ev->R);
  free(ev->N);
  free(ev->Q);
  free(ev->blend);
  free(ev->signs);
  free(ev->lm);
  free(ev->g3);
  free(ev->g1);
  free(ev->db);
  free(ev->dM);
  free(ev->dG);
  free(ev->dQ);
  free(ev);
}

/* Double weights of a fixed-width table, renormalised per vertex (unused slots stay 0). */
static void normalise_weights(const int32_t *idx, const float *w, size_t nv, size_t width,
                              double *out) {
  for (size_t i = 0; i < nv; i++) {
    double sum = 0.0;
    for (size_t s = 0; s < width; s++)
      if (idx[i * width + s] >= 0) sum += w[i * width + s];
    for (size_t s = 0; s < width; s++)
      out[i * width + s] = idx[i * width + s] >= 0 && sum > 0.0 ? w[i * width + s] / sum : 0.0;
  }
}

/* CSR of the slots with a positive weight per target, in slot (= vertex) order, with each
 * slot's vertex and weight; slots_out may be NULL. */
static int invert_table(const int32_t *idx, const double *w, size_t n_slots_total, size_t width,
                        size_t n_targets, uint32_t **offsets_out, uint32_t **slots_out,
                        uint32_t **verts_out, double **weights_out) {
  uint32_t *off = hfc_calloc_array(n_targets + 1, sizeof *off);
  if (!off) return HFC_ENOMEM;
  for (size_t e = 0; e < n_slots_total; e++)
    if (idx[e] >= 0 && w[e] > 0.0) off[idx[e] + 1]++;
  for (size_t k = 0; k < n_targets; k++) off[k + 1] += off[k];
  uint32_t *slots = hfc_malloc_array(off[n_targets], sizeof *slots);
  uint32_t *verts = hfc_malloc_array(off[n_targets], sizeof *verts);
  double *wts = hfc_malloc_array(off[n_targets], sizeof *wts);
  uint32_t *fill = hfc_malloc_array(n_targets + 1, sizeof *fill);
  if (!slots || !verts || !wts || !fill) {
    free(off), free(slots), free(verts), free(wts), free(fill);
    return HFC_ENOMEM;
  }
  memcpy(fill, off, (n_targets + 1) * sizeof *fill);
  for (size_t e = 0; e < n_slots_total; e++)
    if (idx[e] >= 0 && w[e] > 0.0) {
      uint32_t at = fill[idx[e]]++;
      slots[at] = (uint32_t)e;
      verts[at] = (uint32_t)(e / width);
      wts[at] = w[e];
    }
  free(fill);
  *offsets_out = off;
  if (slots_out)
    *slots_out = slots;
  else
    free(slots);
  *verts_out = verts;
  *weights_out = wts;
  return HFC_OK;
}

int hfc_character_eval_create(const hfc_character *c, const hfc_character_eval_opts *opts,
                              hfc_character_eval **out) {
  *out = NULL;
  const char *label = c->name[0] ? c->name : "character";
  HFC_FORWARD_IF_ERROR(hfc_character_validate(c, label));
  hfc_skinning_mode mode = opts ? opts->skinning : HFC_SKINNING_DQS;
  HFC_RETURN_ERROR_IF(mode != HFC_SKINNING_DQS && mode != HFC_SKINNING_LBS, HFC_EINVAL,
                      "%s: unknown skinning mode %d", label, (int)mode);
  size_t nv = c->mesh->n_vertices;
  HFC_RETURN_ERROR_IF(
      nv * c->n_influences >= UINT32_MAX || (c->n_nodes && nv * c->n_vertex_nodes >= UINT32_MAX),
      HFC_EUNSUPPORTED, "%s: too many weight slots (%zu vertices)", label, nv);
  int rc = HFC_OK;
  hfc_character_eval *ev = hfc_calloc_array(1, sizeof *ev);
  if (!ev) return HFC_ENOMEM;
  ev->c = c;
  ev->mode = mode;
  ev->nv = nv;
  ev->nj = c->skeleton.n_joints;
  ev->n_inf = c->n_influences;
  ev->nn = c->n_nodes;
  ev->n_slots = c->n_nodes ? c->n_vertex_nodes : 0;
  ev->nl = c->n_landmarks;
  ev->nb = c->n_blendshapes;
  ev->n_blocks = (nv + BLOCK - 1) / BLOCK;
  HFC_CHECK_GOTO(rc, hfc_fk_create(&c->skeleton, &ev->fk), fail);
  size_t nv3 = 3 * nv, nn = ev->nn, nj = ev->nj;
  HFC_NEW_ARRAY(ev->x0, nv3);
  HFC_NEW_ARRAY(ev->skin_w, nv * ev->n_inf);
  HFC_NEW_ARRAY(ev->node_w, nv * ev->n_slots + 1);
  HFC_NEW_ARRAY(ev->g, 3 * nn + 1);
  HFC_NEW_ARRAY(ev->x1, nv3);
  HFC_NEW_ARRAY(ev->x3, nv3);
  HFC_NEW_ARRAY(ev->Y, nv3);
  HFC_NEW_ZEROED(ev->A, 3 * nn + 1);
  HFC_NEW_ARRAY(ev->R, 9 * nn + 1);
  HFC_NEW_ARRAY(ev->N, 12 * nn + 1);
  HFC_NEW_ARRAY(ev->Q, 8 * nj);
  HFC_NEW_ARRAY(ev->lm, 3 * ev->nl + 1);
  HFC_NEW_ARRAY(ev->g3, nv3);
  HFC_NEW_ARRAY(ev->g1, nv3);
  HFC_NEW_ARRAY(ev->dM, 16 * nj);
  HFC_NEW_ARRAY(ev->dG, 16 * nj);
  HFC_NEW_ARRAY(ev->dQ, 8 * nj);
  if (mode == HFC_SKINNING_DQS) {
    HFC_NEW_ARRAY(ev->blend, 8 * nv);
    HFC_NEW_ARRAY(ev->signs, nv * ev->n_inf);
    HFC_NEW_ARRAY(ev->db, 8 * nv);
  }
  if (!ev->x0 || !ev->skin_w || !ev->node_w || !ev->g || !ev->x1 || !ev->x3 || !ev->Y || !ev->A ||
      !ev->R || !ev->N || !ev->Q || !ev->lm || !ev->g3 || !ev->g1 || !ev->dM || !ev->dG ||
      !ev->dQ || (mode == HFC_SKINNING_DQS && (!ev->blend || !ev->signs || !ev->db)))
    HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory for the evaluator", label);
  for (size_t e = 0; e < nv3; e++) ev->x0[e] = c->mesh->positions[e];
  normalise_weights(c->skin_joints, c->skin_weights, nv, ev->n_inf, ev->skin_w);
  HFC_CHECK_GOTO(rc,
                 invert_table(c->skin_joints, ev->skin_w, nv * ev->n_inf, ev->n_inf, nj,
                              &ev->joint_offsets, &ev->joint_slots, &ev->joint_verts, &ev->joint_w),
                 fail);
  if (nn) {
    for (size_t e = 0; e < 3 * nn; e++) ev->g[e] = c->graph_nodes[e];
    normalise_weights(c->vertex_nodes, c->vertex_node_weights, nv, ev->n_slots, ev->node_w);
    HFC_CHECK_GOTO(rc,
                   invert_table(c->vertex_nodes, ev->node_w, nv * ev->n_slots, ev->n_slots, nn,
                                &ev->node_offsets, NULL, &ev->node_verts, &ev->node_w_inv),
                   fail);
  }
  *out = ev;
  return HFC_OK;
fail:
  hfc_character_eval_free(ev);
  return rc;
}

int hfc_character_eval_run(hfc_character_eval *ev, const hfc_character_params *p, double *Y,
                           double *landmarks) {
  static const hfc_character_params zero_params;
  if (!p) p = &zero_params;
  const hfc_character *c = ev->c;
  size_t nn = ev->nn;
  hfc_fk_eval(ev->fk, p->theta, p->alpha, p->t);
  const double *M = hfc_fk_skinning(ev->fk), *G = hfc_fk_global(ev->fk);
  if (ev->mode == HFC_SKINNING_DQS) hfc_skinning_dq_from_transforms(ev->nj, M, ev->Q);
  if (nn) {
    if (p->A)
      memcpy(ev->A, p->A, 3 * nn * sizeof *ev->A);
    else
      memset(ev->A, 0, 3 * nn * sizeof *ev->A);
    long n_nodes = (long)nn;
#pragma omp parallel for schedule(static) if (nn * 64 >= PARALLEL_MIN_WORK)
    for (long k = 0; k < n_nodes; k++) {
      hfc_deform_node_rotations(1, ev->A + 3 * k, ev->R + 9 * k);
      hfc_deform_node_affines(1, ev->g + 3 * k, ev->R + 9 * k, p->T ? p->T + 3 * k : NULL,
                              ev->N + 12 * k);
    }
  }
  ev->x1c = ev->x0;
  if (p->beta && ev->nb) {
    memcpy(ev->x1, ev->x0, 3 * ev->nv * sizeof *ev->x1);
    hfc_deform_blendshapes(ev->nb, c->blend_offsets, c->blend_vertices, c->blend_deltas, p->beta,
                           ev->x1);
    ev->x1c = ev->x1;
  }
  const double *x1 = ev->x1c, *d = p->d;
  long n_blocks = (long)ev->n_blocks;
  int par = ev->nv * (ev->n_inf + ev->n_slots) * 12 >= PARALLEL_MIN_WORK;
#pragma omp parallel for schedule(static) if (par)
  for (long blk = 0; blk < n_blocks; blk++) {
    size_t i0 = (size_t)blk * BLOCK, n = ev->nv - i0 < BLOCK ? ev->nv - i0 : BLOCK;
    double *x3 = ev->x3 + 3 * i0;
    if (nn)
      hfc_deform_embedded_affine(n, ev->n_slots, c->vertex_nodes + i0 * ev->n_slots,
                                 ev->node_w + i0 * ev->n_slots, ev->N, x1 + 3 * i0, x3);
    else
      memcpy(x3, x1 + 3 * i0, 3 * n * sizeof *x3);
    if (d)
      for (size_t e = 0; e < 3 * n; e++) x3[e] += d[3 * i0 + e];
    const int32_t *jt = c->skin_joints + i0 * ev->n_inf;
    const double *wt = ev->skin_w + i0 * ev->n_inf;
    if (ev->mode == HFC_SKINNING_LBS)
      hfc_skinning_lbs(n, ev->n_inf, jt, wt, M, x3, ev->Y + 3 * i0);
    else
      hfc_skinning_dqs(n, ev->n_inf, jt, wt, ev->Q, x3, ev->Y + 3 * i0, ev->blend + 8 * i0,
                       ev->signs + i0 * ev->n_inf);
  }
  for (size_t l = 0; l < ev->nl; l++) {
    const double *g = G + 16 * (size_t)c->landmark_joints[l], *o = c->landmark_offsets + 3 * l;
    for (int r = 0; r < 3; r++)
      ev->lm[3 * l + r] =
          g[4 * r] * o[0] + g[4 * r + 1] * o[1] + g[4 * r + 2] * o[2] + g[4 * r + 3];
  }
  if (Y) memcpy(Y, ev->Y, 3 * ev->nv * sizeof *Y);
  if (landmarks) memcpy(landmarks, ev->lm, 3 * ev->nl * sizeof *landmarks);
  ev->have_run = 1;
  return HFC_OK;
}

/* dL/dM_j (LBS) or dL/dQ_j (DQS) for one joint, gathered over its slots. */
static void gather_joint(const hfc_character_eval *ev, size_t j, const double *dY) {
  uint32_t s0 = ev->joint_offsets[j], s1 = ev->joint_offsets[j + 1];
  if (ev->mode == HFC_SKINNING_LBS) {
    double m00 = 0, m01 = 0, m02 = 0, m03 = 0, m10 = 0, m11 = 0, m12 = 0, m13 = 0;
    double m20 = 0, m21 = 0, m22 = 0, m23 = 0;
    for (uint32_t s = s0; s < s1; s++) {
      size_t i = ev->joint_verts[s];
      const double *p = ev->x3 + 3 * i, *g = dY + 3 * i, w = ev->joint_w[s];
      double a = w * g[0], b = w * g[1], c = w * g[2], px = p[0], py = p[1], pz = p[2];
      m00 += a * px, m01 += a * py, m02 += a * pz, m03 += a;
      m10 += b * px, m11 += b * py, m12 += b * pz, m13 += b;
      m20 += c * px, m21 += c * py, m22 += c * pz, m23 += c;
    }
    const double acc[16] = {m00, m01, m02, m03, m10, m11, m12, m13, m20, m21, m22, m23, 0, 0, 0, 0};
    memcpy(ev->dM + 16 * j, acc, sizeof acc);
  } else {
    double acc[8] = {0};
    for (uint32_t s = s0; s < s1; s++) {
      double ws = ev->joint_w[s] * ev->signs[ev->joint_slots[s]];
      const double *b = ev->db + 8 * (size_t)ev->joint_verts[s];
      for (int a = 0; a < 8; a++) acc[a] += ws * b[a];
    }
    memcpy(ev->dQ + 8 * j, acc, sizeof acc);
  }
}

/* dL/dR_k and dL/dT_k of one node, gathered over its slots; dR goes to dA. Scalar accumulators:
 * arrays indexed in loops stay in memory at -O2 and halve the speed of this hot loop. */
static void gather_node(const hfc_character_eval *ev, size_t k, const hfc_character_grads *gr) {
  const double gx = ev->g[3 * k], gy = ev->g[3 * k + 1], gz = ev->g[3 * k + 2];
  double r00 = 0, r01 = 0, r02 = 0, r10 = 0, r11 = 0, r12 = 0, r20 = 0, r21 = 0, r22 = 0;
  double t0 = 0, t1 = 0, t2 = 0;
  for (uint32_t s = ev->node_offsets[k]; s < ev->node_offsets[k + 1]; s++) {
    size_t i = ev->node_verts[s];
    const double *dy = ev->g3 + 3 * i, *p = ev->x1c + 3 * i, w = ev->node_w_inv[s];
    double a = w * dy[0], b = w * dy[1], c = w * dy[2];
    double qx = p[0] - gx, qy = p[1] - gy, qz = p[2] - gz;
    t0 += a, t1 += b, t2 += c;
    r00 += a * qx, r01 += a * qy, r02 += a * qz;
    r10 += b * qx, r11 += b * qy, r12 += b * qz;
    r20 += c * qx, r21 += c * qy, r22 += c * qz;
  }
  if (gr->T) gr->T[3 * k] = t0, gr->T[3 * k + 1] = t1, gr->T[3 * k + 2] = t2;
  if (gr->A) {
    const double dR[9] = {r00, r01, r02, r10, r11, r12, r20, r21, r22};
    hfc_fk_rodrigues_vjp(ev->A + 3 * k, dR, gr->A + 3 * k);
  }
}

int hfc_character_eval_vjp(hfc_character_eval *ev, const double *dY, const double *dlandmarks,
                           const hfc_character_grads *gr) {
  HFC_RETURN_ERROR_IF(!ev->have_run, HFC_EINVAL,
                      "%s: character VJP called before the character was evaluated",
                      ev->c->name[0] ? ev->c->name : "character");
  const hfc_character *c = ev->c;
  size_t nv = ev->nv, nn = ev->nn, nj = ev->nj;
  if (gr->theta) memset(gr->theta, 0, c->skeleton.n_dofs * sizeof *gr->theta);
  if (gr->alpha) memset(gr->alpha, 0, 3 * sizeof *gr->alpha);
  if (gr->t) memset(gr->t, 0, 3 * sizeof *gr->t);
  if (gr->A) memset(gr->A, 0, 3 * nn * sizeof *gr->A);
  if (gr->T) memset(gr->T, 0, 3 * nn * sizeof *gr->T);
  if (gr->d) memset(gr->d, 0, 3 * nv * sizeof *gr->d);
  if (gr->beta) memset(gr->beta, 0, ev->nb * sizeof *gr->beta);
  int need_pose = gr->theta || gr->alpha || gr->t;
  int need_nodes = nn && (gr->A || gr->T) && dY;
  int need_beta = gr->beta && ev->nb && dY;
  int need_g3 = dY && (need_nodes || gr->d || need_beta);
  int need_db = dY && need_pose && ev->mode == HFC_SKINNING_DQS;
  const double *M = hfc_fk_skinning(ev->fk);
  int par = nv * (ev->n_inf + ev->n_slots) * 12 >= PARALLEL_MIN_WORK;

  if (need_g3 || need_db) {
    long n_blocks = (long)ev->n_blocks;
#pragma omp parallel for schedule(static) if (par)
    for (long blk = 0; blk < n_blocks; blk++) {
      size_t i0 = (size_t)blk * BLOCK, n = nv - i0 < BLOCK ? nv - i0 : BLOCK;
      double *g3 = need_g3 ? ev->g3 + 3 * i0 : NULL;
      if (g3) memset(g3, 0, 3 * n * sizeof *g3);
      const double *x3 = ev->x3 + 3 * i0, *dy = dY + 3 * i0;
      if (ev->mode == HFC_SKINNING_LBS) {
        if (g3)
          hfc_skinning_lbs_vjp(n, ev->n_inf, c->skin_joints + i0 * ev->n_inf,
                               ev->skin_w + i0 * ev->n_inf, M, x3, dy, g3, NULL);
      } else {
        hfc_skinning_dqs_vjp_vertices(n, ev->blend + 8 * i0, x3, dy, g3,
                                      need_db ? ev->db + 8 * i0 : NULL);
      }
      if (need_beta) {
        double *g1 = ev->g1 + 3 * i0;
        if (nn) {
          memset(g1, 0, 3 * n * sizeof *g1);
          hfc_deform_embedded_vjp(n, ev->n_slots, c->vertex_nodes + i0 * ev->n_slots,
                                  ev->node_w + i0 * ev->n_slots, ev->g, ev->R, ev->x1c + 3 * i0, g3,
                                  g1, NULL, NULL);
        } else {
          memcpy(g1, g3, 3 * n * sizeof *g1);
        }
      }
    }
  }

  if (need_pose) {
    const double *dM = NULL, *dG = NULL;
    if (dY) {
      long n_joints = (long)nj;
      /* Joints own very different numbers of slots: dynamic scheduling balances them, and each
       * joint's sum is still formed by one thread in slot order. */
#pragma omp parallel for schedule(dynamic, 1) if (par)
      for (long j = 0; j < n_joints; j++) gather_joint(ev, (size_t)j, dY);
      if (ev->mode == HFC_SKINNING_DQS) {
        memset(ev->dM, 0, 16 * nj * sizeof *ev->dM);
        hfc_skinning_dq_from_transforms_vjp(nj, M, ev->dQ, ev->dM);
      }
      dM = ev->dM;
    }
    if (dlandmarks && ev->nl) {
      memset(ev->dG, 0, 16 * nj * sizeof *ev->dG);
      for (size_t l = 0; l < ev->nl; l++) {
        double *g = ev->dG + 16 * (size_t)c->landmark_joints[l];
        const double *o = c->landmark_offsets + 3 * l, *dl = dlandmarks + 3 * l;
        for (int r = 0; r < 3; r++) {
          g[4 * r] += dl[r] * o[0];
          g[4 * r + 1] += dl[r] * o[1];
          g[4 * r + 2] += dl[r] * o[2];
          g[4 * r + 3] += dl[r];
        }
      }
      dG = ev->dG;
    }
    hfc_fk_vjp(ev->fk, dG, dM, gr->theta, gr->alpha, gr->t);
  }

  if (need_nodes) {
    long n_nodes = (long)nn;
#pragma omp parallel for schedule(static) if (par)
    for (long k = 0; k < n_nodes; k++) gather_node(ev, (size_t)k, gr);
  }
  if (gr->d && dY) memcpy(gr->d, ev->g3, 3 * nv * sizeof *gr->d);
  if (need_beta) {
    long n_shapes = (long)ev->nb;
    int par_b = (size_t)c->blend_offsets[ev->nb] * 6 >= PARALLEL_MIN_WORK;
#pragma omp parallel for schedule(dynamic, 1) if (par_b)
    for (long b = 0; b < n_shapes; b++)
      hfc_deform_blendshapes_vjp(1, c->blend_offsets + b, c->blend_vertices, c->blend_deltas,
                                 ev->g1, gr->beta + b);
  }
  return HFC_OK;
}

const double *hfc_character_eval_vertices(const hfc_character_eval *ev) { return ev->Y; }
const double *hfc_character_eval_landmarks(const hfc_character_eval *ev) { return ev->lm; }
const double *hfc_character_eval_joints(const hfc_character_eval *ev) {
  return hfc_fk_global(ev->fk);
}
const double *hfc_character_eval_skinning_transforms(const hfc_character_eval *ev) {
  return hfc_fk_skinning(ev->fk);
}

void hfc_character_eval_normals(const hfc_character_eval *ev, double *normals) {
  const hfc_mesh *m = ev->c->mesh;
  const double *Y = ev->Y;
  memset(normals, 0, 3 * ev->nv * sizeof *normals);
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t o0 = m->face_offsets[f], o1 = m->face_offsets[f + 1];
    const uint32_t *fv = m->face_vertices;
    const double *a = Y + 3 * (size_t)fv[o0];
    for (uint32_t o = o0 + 1; o + 1 < o1; o++) {
      const double *b = Y + 3 * (size_t)fv[o], *cc = Y + 3 * (size_t)fv[o + 1];
      double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
      double v[3] = {cc[0] - a[0], cc[1] - a[1], cc[2] - a[2]};
      /* Twice the triangle's area times its unit normal: area weighting for free. */
      double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]};
      const uint32_t tri[3] = {fv[o0], fv[o], fv[o + 1]};
      for (int t = 0; t < 3; t++)
        for (int r = 0; r < 3; r++) normals[3 * (size_t)tri[t] + r] += n[r];
    }
  }
  for (size_t i = 0; i < ev->nv; i++) {
    double *n = normals + 3 * i, l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (l > 0.0) n[0] /= l, n[1] /= l, n[2] /= l;
  }
}
