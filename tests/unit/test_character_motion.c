/* Issue 3, criterion 3: the MakeHuman body with MakeHuman's artist weights, posed by dual-quaternion
 * skinning with every BVH clip in the shared data, has no joint flips or sign jumps.
 *
 * A flip shows as vertices jumping while the skeleton moves smoothly. So per frame step f we take
 * S_f, the largest vertex displacement, and J_f, the largest joint displacement, and require
 * S_f < 5 max(median_f S, J_f). J_f also covers the 137 keypoint landmarks (fingertips, face),
 * which ride rigidly on their joints, so that a rig without finger bones (cmu_mb) is judged
 * against how far its hands really travel. The plain "5x its median" rule fails on the source clips
 * themselves (a clip that stands still and then jumps has a tiny median; docs/character.md
 * measures 97x and 1262x on the BVH joints), so the skeleton's own step is the yardstick where
 * the actor really moves fast. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character_eval.h"
#include "character/hfc_makehuman.h"
#include "character/hfc_retarget.h"
#include "hfc_test.h"
#include "hfc_test_clips.h"

#define CLIPS HFC_TEST_BVH_CLIPS
#define N_CLIPS (sizeof CLIPS / sizeof CLIPS[0])
/* The first frames of each clip: enough to cover every kind of motion, and keeps the test short. */
#define MAX_FRAMES 240

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double max_step(const double *a, const double *b, size_t n, size_t stride) {
  double m = 0.0;
  for (size_t i = 0; i < n; i++) {
    const double *p = a + i * stride, *q = b + i * stride;
    double d = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                    (p[2] - q[2]) * (p[2] - q[2]));
    if (d > m) m = d;
  }
  return m;
}

/* Joint origins are the translation column of G_j. */
static void joint_origins(const double *G, size_t n, double *out) {
  for (size_t j = 0; j < n; j++) {
    out[3 * j] = G[16 * j + 3];
    out[3 * j + 1] = G[16 * j + 7];
    out[3 * j + 2] = G[16 * j + 11];
  }
}

static void run_rig(hfc_makehuman_rig rig) {
  const char *data = hfc_test_data_dir();
  if (!data) skip();
  char dir[1024];
  snprintf(dir, sizeof dir, "%s/makehuman", data);
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  o.rig = rig;
  o.expressions = 0;
  hfc_character *c = NULL;
  HFC_ASSERT_OK(hfc_makehuman_load(dir, &o, &c));
  hfc_character_eval *ev = NULL;
  HFC_ASSERT_OK(hfc_character_eval_create(c, NULL, &ev));
  size_t nv = c->mesh->n_vertices, nj = c->skeleton.n_joints;

  /* Rest pose: all parameters zero reproduce the canonical mesh. */
  hfc_character_params p0 = {0};
  HFC_ASSERT_OK(hfc_character_eval_run(ev, &p0, NULL, NULL));
  const double *Y = hfc_character_eval_vertices(ev);
  double rest_err = 0.0;
  for (size_t i = 0; i < 3 * nv; i++) {
    double d = fabs(Y[i] - (double)c->mesh->positions[i]);
    if (d > rest_err) rest_err = d;
  }
  printf("%s: rest pose max error %.3g m\n", hfc_makehuman_rig_name(rig), rest_err);
  assert_true(rest_err < 1e-6);

  double *prev_v = malloc(3 * nv * sizeof(double)), *prev_j = malloc(3 * nj * sizeof(double));
  double *cur_j = malloc(3 * nj * sizeof(double));
  size_t nl = c->n_landmarks;
  double *prev_l = malloc((3 * nl + 1) * sizeof(double));
  double *S = malloc(MAX_FRAMES * sizeof(double)), *J = malloc(MAX_FRAMES * sizeof(double));
  double *sorted = malloc(MAX_FRAMES * sizeof(double));
  assert_non_null(prev_v);
  double worst = 0.0;
  for (size_t k = 0; k < N_CLIPS; k++) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", data, CLIPS[k]);
    hfc_bvh *b = NULL;
    HFC_ASSERT_OK(hfc_bvh_read(path, NULL, &b));
    hfc_retarget_opts ro = {0};
    hfc_motion *m = NULL;
    HFC_ASSERT_OK(hfc_retarget_bvh(b, path, &c->skeleton, &ro, &m));
    size_t nf = m->n_frames < MAX_FRAMES ? m->n_frames : MAX_FRAMES;
    size_t n_steps = 0;
    for (size_t f = 0; f < nf; f++) {
      hfc_character_params p = {0};
      p.theta = m->theta + f * m->n_dofs;
      p.alpha = m->alpha + 3 * f;
      p.t = m->t + 3 * f;
      HFC_ASSERT_OK(hfc_character_eval_run(ev, &p, NULL, NULL));
      const double *V = hfc_character_eval_vertices(ev);
      for (size_t i = 0; i < 3 * nv; i++) assert_true(isfinite(V[i]));
      joint_origins(hfc_character_eval_joints(ev), nj, cur_j);
      if (f > 0) {
        S[n_steps] = max_step(V, prev_v, nv, 3);
        J[n_steps] = max_step(cur_j, prev_j, nj, 3);
        double jl = max_step(hfc_character_eval_landmarks(ev), prev_l, nl, 3);
        if (jl > J[n_steps]) J[n_steps] = jl;
        n_steps++;
      }
      memcpy(prev_v, V, 3 * nv * sizeof(double));
      memcpy(prev_j, cur_j, 3 * nj * sizeof(double));
      memcpy(prev_l, hfc_character_eval_landmarks(ev), 3 * nl * sizeof(double));
    }
    double clip_worst = 0.0;
    if (n_steps > 0) {
      memcpy(sorted, S, n_steps * sizeof(double));
      qsort(sorted, n_steps, sizeof(double), cmp_double);
      double median = sorted[n_steps / 2];
      for (size_t s = 0; s < n_steps; s++) {
        double yard = J[s] > median ? J[s] : median;
        double r = yard > 0.0 ? S[s] / yard : (S[s] > 1e-12 ? INFINITY : 0.0);
        if (r > clip_worst) clip_worst = r;
      }
    }
    printf("%s  %-48s %4zu frames  worst step ratio %.2f\n", hfc_makehuman_rig_name(rig), CLIPS[k],
           nf, clip_worst);
    assert_true(clip_worst < 5.0);
    if (clip_worst > worst) worst = clip_worst;
    hfc_motion_free(m);
    hfc_bvh_free(b);
  }
  printf("%s: worst step ratio over all clips %.2f (limit 5)\n", hfc_makehuman_rig_name(rig),
         worst);
  free(prev_v), free(prev_j), free(prev_l), free(cur_j), free(S), free(J), free(sorted);
  hfc_character_eval_free(ev);
  hfc_character_free(c);
}

/* The default rig carries MakeHuman's artist weights (default_weights.mhw) directly. */
static void test_default_rig_artist_weights(void **state) {
  (void)state;
  run_rig(HFC_MAKEHUMAN_RIG_DEFAULT);
}

/* cmu_mb: the rig the MotionBuilder-style CMU clips map onto one to one. */
static void test_cmu_mb_rig(void **state) {
  (void)state;
  run_rig(HFC_MAKEHUMAN_RIG_CMU_MB);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_default_rig_artist_weights),
      cmocka_unit_test(test_cmu_mb_rig),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
