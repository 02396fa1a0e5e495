#include "rig/hfc_rigcompare.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character_eval.h"
#include "character/hfc_retarget.h"
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_rng.h"

void hfc_rigcompare_poses_free(hfc_rigcompare_poses *p) {
  if (!p) return;
  free(p->theta);
  free(p->alpha);
  free(p->t);
  free(p);
}

static int poses_alloc(size_t n_frames, size_t n_dofs, hfc_rigcompare_poses **out) {
  hfc_rigcompare_poses *p = calloc(1, sizeof *p);
  if (!p) return hfc_error_set(HFC_ENOMEM, "poses: out of memory");
  p->n_frames = n_frames;
  p->n_dofs = n_dofs;
  HFC_NEW_ZEROED(p->theta, n_frames * n_dofs + 1);
  HFC_NEW_ZEROED(p->alpha, 3 * n_frames + 1);
  HFC_NEW_ZEROED(p->t, 3 * n_frames + 1);
  if (!p->theta || !p->alpha || !p->t) {
    hfc_rigcompare_poses_free(p);
    return HFC_ENOMEM;
  }
  *out = p;
  return HFC_OK;
}

int hfc_rigcompare_clip_poses(const hfc_skeleton *s, const char *const *paths, size_t n_clips,
                              size_t n_frames, hfc_rigcompare_poses **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(n_clips == 0 || n_frames == 0, HFC_EINVAL, "poses: no clips or no frames");
  hfc_rigcompare_poses *p = NULL;
  HFC_FORWARD_IF_ERROR(poses_alloc(n_frames, s->n_dofs, &p));
  int rc = HFC_OK;
  size_t f_out = 0;
  for (size_t k = 0; k < n_clips; k++) {
    size_t a = (size_t)floor((double)k * n_frames / n_clips + 0.5);
    size_t b = (size_t)floor((double)(k + 1) * n_frames / n_clips + 0.5);
    size_t want = b - a;
    if (!want) continue;
    hfc_bvh *bvh = NULL;
    hfc_motion *m = NULL;
    HFC_CHECK_GOTO(rc, hfc_bvh_read(paths[k], NULL, &bvh), out);
    rc = hfc_retarget_bvh(bvh, paths[k], s, NULL, &m);
    hfc_bvh_free(bvh);
    if (rc < 0) goto out;
    for (size_t q = 0; q < want; q++) {
      size_t f = want > 1 ? (size_t)floor((double)q * (m->n_frames - 1) / (want - 1) + 0.5) : 0;
      if (f >= m->n_frames) f = m->n_frames - 1;
      memcpy(p->theta + f_out * s->n_dofs, m->theta + f * m->n_dofs, s->n_dofs * sizeof(double));
      memcpy(p->alpha + 3 * f_out, m->alpha + 3 * f, 3 * sizeof(double));
      memcpy(p->t + 3 * f_out, m->t + 3 * f, 3 * sizeof(double));
      f_out++;
    }
    p->n_clips_used++;
    hfc_motion_free(m);
  }
  p->n_frames = f_out;
out:
  if (rc < 0) {
    hfc_rigcompare_poses_free(p);
    return rc;
  }
  *out = p;
  return HFC_OK;
}

int hfc_rigcompare_random_poses(const hfc_skeleton *s, size_t n_frames, double amplitude,
                                unsigned long long seed, hfc_rigcompare_poses **out) {
  *out = NULL;
  hfc_rigcompare_poses *p = NULL;
  HFC_FORWARD_IF_ERROR(poses_alloc(n_frames, s->n_dofs, &p));
  uint64_t st = seed;
  for (size_t f = 0; f < n_frames; f++)
    for (size_t d = 0; d < s->n_dofs; d++) {
      double v = amplitude * (2.0 * hfc_rng_unit(hfc_rng_splitmix64(&st)) - 1.0);
      if (v < s->dofs[d].lo) v = s->dofs[d].lo;
      if (v > s->dofs[d].hi) v = s->dofs[d].hi;
      p->theta[f * s->n_dofs + d] = v;
    }
  p->n_clips_used = 0;
  *out = p;
  return HFC_OK;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int hfc_rigcompare_run(const hfc_character *ref, const hfc_character *test,
                       const hfc_rigcompare_poses *p, hfc_rigcompare_result *out) {
  memset(out, 0, sizeof *out);
  size_t nv = ref->mesh->n_vertices;
  HFC_RETURN_ERROR_IF(test->mesh->n_vertices != nv, HFC_EMISMATCH,
                      "compare: %zu vs %zu vertices", nv, test->mesh->n_vertices);
  HFC_RETURN_ERROR_IF(ref->skeleton.n_joints != test->skeleton.n_joints ||
                          ref->skeleton.n_dofs != test->skeleton.n_dofs ||
                          ref->skeleton.n_dofs != p->n_dofs,
                      HFC_EMISMATCH, "compare: the skeletons differ (%zu / %zu joints)",
                      ref->skeleton.n_joints, test->skeleton.n_joints);
  HFC_RETURN_ERROR_IF(p->n_frames == 0, HFC_EINVAL, "compare: no poses");
  int rc = HFC_OK;
  double *dist = NULL;
  hfc_character_eval *ea = NULL, *eb = NULL;
  size_t n = nv * p->n_frames;
  HFC_NEW_ARRAY(dist, n);
  if (!dist) return HFC_ENOMEM;
  for (int mode = 0; mode < 2; mode++) {
    hfc_character_eval_opts o = {mode == 0 ? HFC_SKINNING_DQS : HFC_SKINNING_LBS};
    HFC_CHECK_GOTO(rc, hfc_character_eval_create(ref, &o, &ea), out);
    HFC_CHECK_GOTO(rc, hfc_character_eval_create(test, &o, &eb), out);
    for (size_t f = 0; f < p->n_frames; f++) {
      hfc_character_params q = {0};
      q.theta = p->theta + f * p->n_dofs;
      q.alpha = p->alpha + 3 * f;
      q.t = p->t + 3 * f;
      HFC_CHECK_GOTO(rc, hfc_character_eval_run(ea, &q, NULL, NULL), out);
      HFC_CHECK_GOTO(rc, hfc_character_eval_run(eb, &q, NULL, NULL), out);
      const double *A = hfc_character_eval_vertices(ea), *B = hfc_character_eval_vertices(eb);
      for (size_t i = 0; i < nv; i++) {
        double dx = A[3 * i] - B[3 * i], dy = A[3 * i + 1] - B[3 * i + 1],
               dz = A[3 * i + 2] - B[3 * i + 2];
        dist[f * nv + i] = sqrt(dx * dx + dy * dy + dz * dz);
      }
    }
    hfc_character_eval_free(ea);
    hfc_character_eval_free(eb);
    ea = eb = NULL;
    double sum = 0.0;
    for (size_t i = 0; i < n; i++) sum += dist[i];
    qsort(dist, n, sizeof *dist, cmp_double);
    out->mean[mode] = sum / (double)n;
    out->p95[mode] = dist[(size_t)floor(0.95 * (double)(n - 1))];
    out->max[mode] = dist[n - 1];
  }
  out->n_samples = n;
out:
  hfc_character_eval_free(ea);
  hfc_character_eval_free(eb);
  free(dist);
  return rc;
}
