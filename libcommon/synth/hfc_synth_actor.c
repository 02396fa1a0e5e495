/* The actor of the synthetic studio and the sequences it performs.
 *
 * The actor is the MakeHuman body (default 163-bone rig, artist weights, the 34 expression
 * units, the OpenPose keypoint map as landmarks) wearing its skirt or tights helper, evaluated
 * with dual-quaternion skinning (character/hfc_character_eval.h). Per frame:
 *   1. parameters: the CMU clip retargeted onto the rig (character/hfc_retarget.h), resampled
 *      to the output frame rate by linear interpolation, root moved so that the performance is
 *      centred on the studio's origin and its lowest vertex touches the floor; finger poses
 *      blended in from MakeHuman's clenched-fist pose with slowly varying weights; blendshape
 *      coefficients of a few expression units as clamped sinusoids;
 *   2. displacements d (canonical pose, along the rest normal): travelling sinusoidal wrinkles
 *      of 2.5-5 cm wavelength on the cloth regions (shirt, trousers, skirt, tights), a few
 *      millimetres deep, changing over time;
 *   3. skirt lag: posed skirt vertices are low-pass filtered over time (an exponential moving
 *      average whose time constant grows from the waistband to the hem), started 8 frames
 *      before frame 0 so that frame 0 already lags;
 *   4. rendering (render/hfc_render.h): SSAA shaded render with the per-camera SH lighting and
 *      the baked albedo texture, composited over the studio room with the actor's floor shadow;
 *      image defects; GT mask = coverage >= 0.5; GT keypoints = projected landmarks with
 *      occlusion-aware confidences; GT surface points seen by at least two cameras.
 *
 * The albedo is procedural: skin, a striped shirt, denim trousers, shoes, a checked skirt or
 * knitted tights, chosen per vertex from the dominant skinning bone, evaluated on the canonical
 * 3D surface point of every texel and baked into a texture of the body's UV layout (clothing
 * UVs moved to the right half), so that the albedo is a plain texture file others can use. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>
#include <omp.h>

#include "character/hfc_bvh.h"
#include "character/hfc_character.h"
#include "character/hfc_character_eval.h"
#include "character/hfc_gltf.h"
#include "character/hfc_makehuman.h"
#include "character/hfc_retarget.h"
#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_image_io.h"
#include "io/hfc_openpose.h"
#include "io/hfc_ply.h"
#include "render/hfc_raster.h"
#include "render/hfc_render.h"
#include "render/hfc_sh.h"
#include "synth/hfc_synth_internal.h"

#define N_BODY_VERTICES 13380 /* base.obj group `body`: vertices 0..13379 */
#define LAG_WARMUP 8          /* frames evaluated before frame 0 to start the skirt lag */
#define N_EXPR_ACTIVE 4       /* expression units animated at once */
#define FIST_POSE "makehuman_poses_cc0/fight01.bvh"

enum { REG_SKIN = 0, REG_SHIRT, REG_TROUSERS, REG_SHOES, REG_SKIRT, REG_TIGHTS, N_REGIONS };

typedef struct wave {
  double k[3]; /* wave vector, rad/m */
  double omega, phase;
} wave;

typedef struct expr_anim {
  int unit;
  double amp, period, phase;
} expr_anim;

struct hfc__actor {
  hfc_character *ch; /* owned */
  hfc_character_eval *ev;
  size_t nv, n_dofs, n_tris;
  uint32_t *tris;     /* [3 n_tris] triangulated faces */
  float *corner_uvs;  /* [6 n_tris] atlas UVs */
  uint8_t *region;    /* [nv] */
  float *cloth_w;     /* [nv] wrinkle amplitude, metres */
  int cloth_outward;  /* clothing layers only move outward (they sit on the body) */
  float *lag_tau;     /* [nv] skirt lag time constant in seconds (0: none) */
  double *rest_normals; /* [3 nv] */
  hfc_image *albedo;    /* U8 RGB texture */
  hfc_motion *motion;
  hfc_bvh *fist;
  char clip_label[256];
  wave waves[4];
  expr_anim expr[N_EXPR_ACTIVE];
  int n_expr;
  double centre[3];
  double shift[3]; /* added to t for the performance: centring and floor contact */
  const hfc_synth_opts *o;
};

/* ---------------------------------------------------------------------------------------- */
/* Loading */

static int region_of_bone(const char *name) {
  if (!strncmp(name, "spine", 5) || !strncmp(name, "breast", 6) || !strncmp(name, "clavicle", 8) ||
      !strncmp(name, "shoulder", 8) || !strncmp(name, "upperarm", 8))
    return REG_SHIRT;
  if (!strcmp(name, "root") || !strncmp(name, "pelvis", 6) || !strncmp(name, "upperleg", 8) ||
      !strncmp(name, "lowerleg", 8))
    return REG_TROUSERS;
  if (!strncmp(name, "foot", 4) || !strncmp(name, "toe", 3)) return REG_SHOES;
  return REG_SKIN;
}

static int build_regions(hfc__actor *a) {
  const hfc_character *c = a->ch;
  HFC_NEW_ARRAY(a->region, a->nv);
  HFC_NEW_ZEROED(a->cloth_w, a->nv);
  HFC_NEW_ZEROED(a->lag_tau, a->nv);
  if (!a->region || !a->cloth_w || !a->lag_tau) return HFC_ENOMEM;
  const hfc_synth_opts *o = a->o;
  int skirt = o->clothing == HFC_SYNTH_CLOTHING_SKIRT;
  double waist = -INFINITY, hem = INFINITY;
  for (size_t i = N_BODY_VERTICES; i < a->nv; i++) {
    double y = c->mesh->positions[3 * i + 1];
    if (y > waist) waist = y;
    if (y < hem) hem = y;
  }
  for (size_t i = 0; i < a->nv; i++) {
    if (i >= N_BODY_VERTICES) {
      a->region[i] = skirt ? REG_SKIRT : REG_TIGHTS;
      a->cloth_w[i] = o->wrinkles ? (skirt ? 0.006f : 0.002f) : 0.0f;
      if (skirt && o->skirt_lag && waist > hem) {
        double s = (waist - c->mesh->positions[3 * i + 1]) / (waist - hem);
        a->lag_tau[i] = (float)(0.08 * s * s);
      }
      continue;
    }
    float best = -1;
    int bj = 0;
    for (size_t k = 0; k < c->n_influences; k++) {
      size_t e = i * c->n_influences + k;
      if (c->skin_joints[e] >= 0 && c->skin_weights[e] > best) {
        best = c->skin_weights[e];
        bj = c->skin_joints[e];
      }
    }
    int r = region_of_bone(c->skeleton.names[bj]);
    a->region[i] = (uint8_t)r;
    /* Painted clothes wrinkle both ways; legs under tights would poke through them. */
    if (o->wrinkles && (r == REG_SHIRT || (r == REG_TROUSERS && skirt))) a->cloth_w[i] = 0.004f;
  }
  a->cloth_outward = 1;
  return HFC_OK;
}

/* Atlas: the body's UVs in the left half, the clothing island (u 0.80..0.95, v 0.88..0.99 in
 * base.obj) stretched over the right half. */
static void atlas_uv(uint32_t v, double *u, double *w) {
  if (v < N_BODY_VERTICES) {
    *u = 0.5 * *u;
  } else {
    *u = 0.5 + 0.5 * fmin(1.0, fmax(0.0, (*u - 0.80) / 0.15));
    *w = fmin(1.0, fmax(0.0, (*w - 0.88) / 0.11));
  }
}

/* The character file of the studio (gt/character.glb): the loaded character with one atlas
 * texcoord per polygon corner and the baked albedo as its texture, so that gt/params and this
 * file reproduce the kinematic part of the GT meshes (docs/synth.md). */
static int write_character(const hfc__actor *a, const char *dir) {
  int rc = HFC_OK;
  char path[4200];
  hfc_character *c = NULL;
  HFC_CHECK_GOTO(rc, hfc_character_clone(a->ch, &c), out);
  hfc_mesh *m = c->mesh;
  size_t nc = hfc_mesh_n_corners(m);
  float *tc = hfc_malloc_array(2 * nc, sizeof *tc);
  uint32_t *ft = hfc_malloc_array(nc, sizeof *ft);
  if (!tc || !ft) {
    free(tc);
    free(ft);
    HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  }
  for (size_t k = 0; k < nc; k++) {
    uint32_t v = m->face_vertices[k];
    double u = 0.5, w = 0.5;
    if (m->face_texcoords && m->face_texcoords[k] != HFC_MESH_NONE) {
      u = m->texcoords[2 * m->face_texcoords[k]];
      w = m->texcoords[2 * m->face_texcoords[k] + 1];
    }
    atlas_uv(v, &u, &w);
    tc[2 * k] = (float)u;
    tc[2 * k + 1] = (float)w;
    ft[k] = (uint32_t)k;
  }
  free(m->texcoords);
  free(m->face_texcoords);
  m->texcoords = tc;
  m->face_texcoords = ft;
  m->n_texcoords = nc;
  free(m->uvs);
  m->uvs = NULL;
  hfc_image_free(c->texture);
  c->texture = NULL;
  HFC_CHECK_GOTO(rc, hfc_image_clone(a->albedo, &c->texture), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, dir, "gt/character.glb"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc_gltf_write(path, c), out);
out:
  hfc_character_free(c);
  return rc;
}

static int build_triangles(hfc__actor *a) {
  const hfc_mesh *m = a->ch->mesh;
  size_t n = 0;
  for (size_t f = 0; f < m->n_faces; f++) n += hfc_mesh_face_size(m, f) - 2;
  a->n_tris = n;
  HFC_NEW_ARRAY(a->tris, 3 * n);
  HFC_NEW_ARRAY(a->corner_uvs, 6 * n);
  if (!a->tris || !a->corner_uvs) return HFC_ENOMEM;
  size_t t = 0;
  for (size_t f = 0; f < m->n_faces; f++) {
    uint32_t o0 = m->face_offsets[f], k = hfc_mesh_face_size(m, f);
    for (uint32_t j = 1; j + 1 < k; j++, t++) {
      uint32_t cs[3] = {o0, o0 + j, o0 + j + 1};
      for (int q = 0; q < 3; q++) {
        uint32_t v = m->face_vertices[cs[q]];
        a->tris[3 * t + q] = v;
        double u = 0.5, w = 0.5;
        if (m->face_texcoords && m->face_texcoords[cs[q]] != HFC_MESH_NONE) {
          u = m->texcoords[2 * m->face_texcoords[cs[q]]];
          w = m->texcoords[2 * m->face_texcoords[cs[q]] + 1];
        } else if (m->uvs) {
          u = m->uvs[2 * v];
          w = m->uvs[2 * v + 1];
        }
        atlas_uv(v, &u, &w);
        a->corner_uvs[6 * t + 2 * q] = (float)u;
        a->corner_uvs[6 * t + 2 * q + 1] = (float)w;
      }
    }
  }
  return HFC_OK;
}

static double fracd(double x) { return x - floor(x); }

/* Procedural albedo of region r at canonical point p (metres). */
static void albedo_at(uint64_t seed, int r, const double p[3], double rgb[3]) {
  double n1 = hfc__vnoise3(seed, p[0] * 25, p[1] * 25, p[2] * 25);
  double n2 = hfc__vnoise3(seed + 7, p[0] * 90, p[1] * 90, p[2] * 90);
  switch (r) {
    case REG_SKIN: {
      double s = 1.0 + 0.05 * n1 + 0.03 * n2;
      rgb[0] = 0.78 * s, rgb[1] = 0.57 * s, rgb[2] = 0.47 * s;
      break;
    }
    case REG_SHIRT: {
      /* Horizontal stripes, 4 cm period, a thin accent line in the light stripe. */
      double ph = fracd(p[1] / 0.04 + 0.15 * n1);
      int dark = ph < 0.5, accent = ph > 0.72 && ph < 0.78;
      double s = 1.0 + 0.04 * n2;
      if (accent)
        rgb[0] = 0.20 * s, rgb[1] = 0.25 * s, rgb[2] = 0.65 * s;
      else if (dark)
        rgb[0] = 0.70 * s, rgb[1] = 0.12 * s, rgb[2] = 0.14 * s;
      else
        rgb[0] = 0.90 * s, rgb[1] = 0.87 * s, rgb[2] = 0.80 * s;
      break;
    }
    case REG_TROUSERS: {
      /* Denim: diagonal twill lines and mottling. */
      double tw = 0.5 + 0.5 * sin(2 * M_PI * (p[1] + p[0] + p[2]) / 0.006);
      double s = 1.0 + 0.12 * n1 + 0.08 * tw;
      rgb[0] = 0.13 * s, rgb[1] = 0.19 * s, rgb[2] = 0.42 * s;
      break;
    }
    case REG_SHOES:
      rgb[0] = 0.14 + 0.02 * n1, rgb[1] = 0.09 + 0.02 * n1, rgb[2] = 0.07 + 0.02 * n1;
      break;
    case REG_SKIRT: {
      /* Tartan-like checks around the body axis (6 cm) and down (6 cm). */
      double ang = atan2(p[0], p[2]) * 0.15;
      int cu = (int)floor(ang / 0.03) & 1, cv = (int)floor(p[1] / 0.03) & 1;
      double base = cu && cv ? 0.35 : (cu || cv ? 0.65 : 1.0);
      rgb[0] = (0.55 * base + 0.05) * (1 + 0.05 * n2);
      rgb[1] = (0.10 * base + 0.05) * (1 + 0.05 * n2);
      rgb[2] = (0.30 * base + 0.12) * (1 + 0.05 * n2);
      break;
    }
    default: { /* tights: dark knit */
      double s = 1.0 + 0.10 * n2 + 0.05 * sin(2 * M_PI * p[1] / 0.004);
      rgb[0] = 0.16 * s, rgb[1] = 0.12 * s, rgb[2] = 0.20 * s;
      break;
    }
  }
  for (int i = 0; i < 3; i++) rgb[i] = rgb[i] < 0 ? 0 : (rgb[i] > 1 ? 1 : rgb[i]);
}

/* Bakes the albedo into a texture: the UV atlas is rasterised as a flat mesh at z = 1 with
 * fx = W, fy = H, cx = cy = 0, so pixel (i, j) is texel (i, j) of the render/hfc_render.h
 * convention (u = (i + 0.5) / W, v = 1 - (j + 0.5) / H); each covered texel takes the albedo of
 * its canonical surface point. Empty texels are then filled from their neighbours (8 passes)
 * so that bilinear sampling across UV seams does not pick up black. */
static int bake_albedo(hfc__actor *a, int tex_h) {
  int rc = HFC_OK, W = 2 * tex_h, H = tex_h;
  float *pos = NULL, *img = NULL;
  uint32_t *tri = NULL;
  uint8_t *filled = NULL;
  hfc_raster *r = NULL;
  hfc_image *tex = NULL;
  size_t nt = a->n_tris;
  HFC_NEW_ARRAY(pos, 9 * nt);
  HFC_NEW_ARRAY(tri, 3 * nt);
  HFC_NEW_ZEROED(img, (size_t)W * H * 3);
  HFC_NEW_ZEROED(filled, (size_t)W * H);
  if (!pos || !tri || !img || !filled) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  for (size_t t = 0; t < nt; t++)
    for (int q = 0; q < 3; q++) {
      pos[9 * t + 3 * q] = a->corner_uvs[6 * t + 2 * q];
      pos[9 * t + 3 * q + 1] = 1.0f - a->corner_uvs[6 * t + 2 * q + 1];
      pos[9 * t + 3 * q + 2] = 1.0f;
      tri[3 * t + q] = (uint32_t)(3 * t + q);
    }
  HFC_CHECK_GOTO(rc, hfc_raster_create(W, H, &r), out);
  hfc_raster_mesh m = {3 * nt, pos, NULL, nt, tri, NULL, NULL, NULL};
  hfc_raster_camera cam = {W, H, 0, 0, {1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}, 0.5};
  HFC_CHECK_GOTO(rc, hfc_raster_draw(r, &m, &cam, "albedo atlas"), out);
  const int32_t *ids = hfc_raster_triangle_ids(r);
  const float *bary = hfc_raster_barycentrics(r);
  const float *rest = a->ch->mesh->positions;
  uint64_t seed = hfc__hash(a->o->seed, HFC__TAG_ACTOR, 77, 0);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      size_t p = (size_t)y * W + x;
      int32_t t = ids[p];
      if (t < 0) continue;
      double P[3] = {0, 0, 0}, rgb[3];
      for (int q = 0; q < 3; q++) {
        uint32_t v = a->tris[3 * t + q];
        for (int c = 0; c < 3; c++) P[c] += bary[3 * p + q] * rest[3 * v + c];
      }
      albedo_at(seed, a->region[a->tris[3 * t]], P, rgb);
      for (int c = 0; c < 3; c++) img[3 * p + c] = (float)rgb[c];
      filled[p] = 1;
    }
  for (int pass = 0; pass < 8; pass++) {
    uint8_t *next = hfc_malloc_array((size_t)W * H, 1);
    if (!next) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
    memcpy(next, filled, (size_t)W * H);
    for (int y = 0; y < H; y++)
      for (int x = 0; x < W; x++) {
        size_t p = (size_t)y * W + x;
        if (filled[p]) continue;
        double acc[3] = {0, 0, 0};
        int n = 0;
        for (int dy = -1; dy <= 1; dy++)
          for (int dx = -1; dx <= 1; dx++) {
            int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
            size_t q = (size_t)yy * W + xx;
            if (!filled[q]) continue;
            for (int c = 0; c < 3; c++) acc[c] += img[3 * q + c];
            n++;
          }
        if (!n) continue;
        for (int c = 0; c < 3; c++) img[3 * p + c] = (float)(acc[c] / n);
        next[p] = 1;
      }
    free(filled);
    filled = next;
  }
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 3, HFC_PIXEL_U8, &tex), out);
  for (int y = 0; y < H; y++) {
    uint8_t *row = hfc_image_row(tex, y);
    for (int i = 0; i < 3 * W; i++) hfc_image_store_f32(row, (size_t)i, HFC_PIXEL_U8, img[(size_t)y * 3 * W + i]);
  }
  a->albedo = tex;
  tex = NULL;
out:
  free(pos);
  free(tri);
  free(img);
  free(filled);
  hfc_raster_free(r);
  hfc_image_free(tex);
  return rc;
}

static void init_animation(hfc__actor *a) {
  hfc__rng r;
  hfc__rng_init(&r, a->o->seed, HFC__TAG_ACTOR, 1, 0);
  for (int i = 0; i < 4; i++) {
    double th = hfc__rng_range(&r, 0, 2 * M_PI), ph = acos(hfc__rng_range(&r, -1, 1));
    double lambda = hfc__rng_range(&r, 0.025, 0.05), kk = 2 * M_PI / lambda;
    a->waves[i].k[0] = kk * sin(ph) * cos(th);
    a->waves[i].k[1] = kk * cos(ph);
    a->waves[i].k[2] = kk * sin(ph) * sin(th);
    a->waves[i].omega = 2 * M_PI * hfc__rng_range(&r, 0.6, 1.6);
    a->waves[i].phase = hfc__rng_range(&r, 0, 2 * M_PI);
  }
  a->n_expr = 0;
  size_t nb = a->ch->n_blendshapes;
  for (int i = 0; i < N_EXPR_ACTIVE && nb > 0; i++) {
    expr_anim *e = &a->expr[a->n_expr++];
    e->unit = (int)(hfc__rng_u64(&r) % nb);
    e->amp = hfc__rng_range(&r, 0.4, 0.9);
    e->period = hfc__rng_range(&r, 0.8, 2.0);
    e->phase = hfc__rng_range(&r, 0, 2 * M_PI);
  }
}

/* ---------------------------------------------------------------------------------------- */
/* Parameters of a frame */

typedef struct frame_params {
  double *theta, *beta, *d; /* [n_dofs], [n_blendshapes], [3 nv] */
  double alpha[3], t[3];
  double time, clip_time;
} frame_params;

static int params_alloc(const hfc__actor *a, frame_params *p) {
  memset(p, 0, sizeof *p);
  HFC_NEW_ZEROED(p->theta, a->n_dofs ? a->n_dofs : 1);
  HFC_NEW_ZEROED(p->beta, a->ch->n_blendshapes ? a->ch->n_blendshapes : 1);
  HFC_NEW_ZEROED(p->d, 3 * a->nv);
  return (p->theta && p->beta && p->d) ? HFC_OK : HFC_ENOMEM;
}

static void params_free(frame_params *p) {
  free(p->theta);
  free(p->beta);
  free(p->d);
}

/* Kinematic parameters of the performance at time `time` (seconds from frame 0), without the
 * centring shift. */
static int performance_params(const hfc__actor *a, double time, frame_params *p) {
  const hfc_motion *mo = a->motion;
  const hfc_synth_opts *o = a->o;
  double dt = mo->frame_time > 0 ? mo->frame_time : 1.0 / 30;
  double dur = (double)(mo->n_frames - 1) * dt;
  double tc = o->clip_start + time;
  if (dur > 0) tc = fmod(tc, dur);
  if (tc < 0) tc += dur;
  double fi = dur > 0 ? tc / dt : 0;
  size_t i0 = (size_t)floor(fi);
  if (i0 >= mo->n_frames - 1) i0 = mo->n_frames > 1 ? mo->n_frames - 2 : 0;
  size_t i1 = mo->n_frames > 1 ? i0 + 1 : 0;
  double w = mo->n_frames > 1 ? fi - (double)i0 : 0;
  if (w < 0) w = 0;
  if (w > 1) w = 1;
  for (size_t k = 0; k < a->n_dofs; k++)
    p->theta[k] = (1 - w) * mo->theta[i0 * mo->n_dofs + k] + w * mo->theta[i1 * mo->n_dofs + k];
  for (int k = 0; k < 3; k++) {
    p->alpha[k] = (1 - w) * mo->alpha[3 * i0 + k] + w * mo->alpha[3 * i1 + k];
    p->t[k] = (1 - w) * mo->t[3 * i0 + k] + w * mo->t[3 * i1 + k];
  }
  p->time = time;
  p->clip_time = tc;
  if (o->fingers && a->fist) {
    double wl = 0.5 - 0.5 * cos(2 * M_PI * time / 1.3);
    double wr = 0.5 - 0.5 * cos(2 * M_PI * time / 1.7 + 1.0);
    HFC_FORWARD_IF_ERROR(hfc_retarget_apply_hand_pose(a->fist, 0, FIST_POSE, &a->ch->skeleton,
                                                      NULL, wl, 1, p->theta));
    HFC_FORWARD_IF_ERROR(hfc_retarget_apply_hand_pose(a->fist, 0, FIST_POSE, &a->ch->skeleton,
                                                      NULL, wr, 2, p->theta));
  }
  memset(p->beta, 0, a->ch->n_blendshapes * sizeof *p->beta);
  if (o->expressions)
    for (int e = 0; e < a->n_expr; e++) {
      const expr_anim *x = &a->expr[e];
      double v = x->amp * sin(2 * M_PI * time / x->period + x->phase);
      p->beta[x->unit] += v > 0 ? v : 0;
    }
  return HFC_OK;
}

static void wrinkles(const hfc__actor *a, double time, double *d) {
  const float *rest = a->ch->mesh->positions;
  for (size_t i = 0; i < a->nv; i++) {
    double amp = a->cloth_w[i];
    if (amp <= 0) {
      d[3 * i] = d[3 * i + 1] = d[3 * i + 2] = 0;
      continue;
    }
    double s = 0;
    for (int k = 0; k < 4; k++) {
      const wave *w = &a->waves[k];
      s += sin(w->k[0] * rest[3 * i] + w->k[1] * rest[3 * i + 1] + w->k[2] * rest[3 * i + 2] +
               w->omega * time + w->phase);
    }
    s *= 0.25;
    double h = i >= N_BODY_VERTICES ? amp * (0.5 + 0.5 * s) : amp * s;
    for (int c = 0; c < 3; c++) d[3 * i + c] = h * a->rest_normals[3 * i + c];
  }
}

/* ---------------------------------------------------------------------------------------- */

static int read_clip(hfc__actor *a) {
  const hfc_synth_opts *o = a->o;
  char clip[4096];
  int rc = HFC_OK;
  hfc_bvh *b = NULL;
  if (o->clip) {
    HFC_RETURN_ERROR_IF(strlen(o->clip) >= sizeof clip, HFC_ERANGE, "--clip: path too long");
    strcpy(clip, o->clip);
  } else {
    int n = snprintf(clip, sizeof clip, "%s/cmu_mocap/%s", o->data_dir, HFC_SYNTH_DEFAULT_CLIP);
    HFC_RETURN_ERROR_IF(n < 0 || (size_t)n >= sizeof clip, HFC_ERANGE, "--data: path too long");
  }
  snprintf(a->clip_label, sizeof a->clip_label, "%s", hfc_path_basename(clip));
  HFC_CHECK_GOTO(rc, hfc_bvh_read(clip, NULL, &b), out);
  HFC_CHECK_GOTO(rc, hfc_retarget_bvh(b, clip, &a->ch->skeleton, NULL, &a->motion), out);
  if (a->motion->n_frames < 1) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s: no frames", clip);
  if (o->fingers) {
    char pose[4096];
    int n = snprintf(pose, sizeof pose, "%s/%s", o->data_dir, FIST_POSE);
    if (n < 0 || (size_t)n >= sizeof pose) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "--data: path too long");
    HFC_CHECK_GOTO(rc, hfc_bvh_read(pose, NULL, &a->fist), out);
  }
out:
  hfc_bvh_free(b);
  return rc;
}

/* Centre and floor: evaluates the performance's frames (without cloth effects) once. */
static int place_performance(hfc__actor *a) {
  const hfc_synth_opts *o = a->o;
  frame_params p;
  int rc = params_alloc(a, &p);
  if (rc < 0) {
    params_free(&p);
    return hfc_error_set(HFC_ENOMEM, "synth: out of memory");
  }
  double min_y = INFINITY, sum_x = 0, sum_z = 0, sum_cy = 0;
  for (int f = 0; f < o->n_frames; f++) {
    HFC_CHECK_GOTO(rc, performance_params(a, f / o->fps, &p), out);
    hfc_character_params cp = {p.theta, p.alpha, p.t, NULL, NULL, NULL, p.beta};
    HFC_CHECK_GOTO(rc, hfc_character_eval_run(a->ev, &cp, NULL, NULL), out);
    const double *Y = hfc_character_eval_vertices(a->ev);
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < a->nv; i++) {
      if (Y[3 * i + 1] < lo) lo = Y[3 * i + 1];
      if (Y[3 * i + 1] > hi) hi = Y[3 * i + 1];
    }
    if (lo < min_y) min_y = lo;
    sum_x += p.t[0];
    sum_z += p.t[2];
    sum_cy += 0.5 * (lo + hi);
  }
  a->shift[0] = -sum_x / o->n_frames;
  a->shift[1] = -min_y;
  a->shift[2] = -sum_z / o->n_frames;
  a->centre[0] = a->centre[2] = 0;
  a->centre[1] = sum_cy / o->n_frames - min_y;
out:
  params_free(&p);
  return rc;
}

int hfc__actor_create(const hfc_synth_opts *o, hfc__actor **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(!o->data_dir || !*o->data_dir, HFC_EINVAL,
                      "no data folder: give --data DIR (the shared assets with makehuman/)");
  int rc = HFC_OK;
  char mh[4096];
  hfc__actor *a = NULL;
  HFC_NEW_ZEROED(a, 1);
  if (!a) return HFC_ENOMEM;
  a->o = o;
  int n = snprintf(mh, sizeof mh, "%s/makehuman", o->data_dir);
  if (n < 0 || (size_t)n >= sizeof mh) HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "--data: path too long");
  hfc_makehuman_opts mo;
  hfc_makehuman_opts_default(&mo);
  mo.clothing = o->clothing == HFC_SYNTH_CLOTHING_SKIRT ? HFC_MAKEHUMAN_CLOTHING_SKIRT
                                                         : HFC_MAKEHUMAN_CLOTHING_TIGHTS;
  mo.expressions = 1;
  mo.keypoints = 1;
  mo.unit_scale = 0.1;
  if (o->clip && !hfc_path_exists(o->clip)) /* fail before the slow load */
    HFC_FAIL_GOTO(rc, out, HFC_ENOENT, "%s: no such file", o->clip);
  HFC_CHECK_GOTO(rc, hfc_makehuman_load(mh, &mo, &a->ch), out);
  a->nv = a->ch->mesh->n_vertices;
  a->n_dofs = a->ch->skeleton.n_dofs;
  HFC_CHECK_GOTO(rc, hfc_character_eval_create(a->ch, NULL, &a->ev), out);
  HFC_CHECK_GOTO(rc, read_clip(a), out);
  HFC_CHECK_GOTO(rc, build_triangles(a), out);
  HFC_CHECK_GOTO(rc, build_regions(a), out);
  HFC_NEW_ARRAY(a->rest_normals, 3 * a->nv);
  if (!a->rest_normals) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  HFC_CHECK_GOTO(rc, hfc_character_eval_run(a->ev, &(hfc_character_params){0}, NULL, NULL), out);
  hfc_character_eval_normals(a->ev, a->rest_normals);
  init_animation(a);
  HFC_CHECK_GOTO(rc, bake_albedo(a, o->width > 256 ? 1024 : 512), out);
  HFC_CHECK_GOTO(rc, place_performance(a), out);
  *out = a;
  a = NULL;
out:
  hfc__actor_free(a);
  return rc;
}

void hfc__actor_free(hfc__actor *a) {
  if (!a) return;
  hfc_character_eval_free(a->ev);
  hfc_character_free(a->ch);
  free(a->tris);
  free(a->corner_uvs);
  free(a->region);
  free(a->cloth_w);
  free(a->lag_tau);
  free(a->rest_normals);
  hfc_image_free(a->albedo);
  hfc_motion_free(a->motion);
  hfc_bvh_free(a->fist);
  free(a);
}

void hfc__actor_centre(const hfc__actor *a, double target[3]) {
  memcpy(target, a->centre, 3 * sizeof(double));
}

/* ---------------------------------------------------------------------------------------- */
/* Lighting */

/* Per-camera SH coefficients (render/hfc_sh.h layout): a soft key light from above and in
 * front, fill and a little second-order variation, times the camera's exposure (the same
 * gain as its view of the room) and a slight white-balance difference. */
static void camera_sh(const hfc_synth_opts *o, int k, double sh[27]) {
  hfc__rng g, r;
  hfc__rng_init(&g, o->seed, HFC__TAG_WALL, 1, (uint64_t)k);
  double gain = hfc__rng_range(&g, 0.95, 1.05);
  hfc__rng_init(&r, o->seed, HFC__TAG_LIGHT, 0, 0);
  double base[9] = {0.78, 0.30, 0.12, 0.08, 0, 0, -0.04, 0, 0};
  for (int i = 4; i < 9; i++) base[i] += hfc__rng_range(&r, -0.03, 0.03);
  hfc__rng_init(&r, o->seed, HFC__TAG_LIGHT, 1, (uint64_t)k);
  double wb[3] = {1 + hfc__rng_range(&r, -0.04, 0.04), 1, 1 + hfc__rng_range(&r, -0.04, 0.04)};
  for (int c = 0; c < 3; c++)
    for (int i = 0; i < 9; i++) sh[9 * c + i] = base[i] * gain * wb[c];
}

static int write_lighting(const hfc_synth_opts *o, const char *dir) {
  hfc_sh_lighting *l = NULL;
  char path[4200];
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, hfc_sh_lighting_create((size_t)o->n_cameras, &l), out);
  for (int k = 0; k < o->n_cameras; k++) {
    l->camera_ids[k] = (uint32_t)k + 1;
    camera_sh(o, k, l->coeffs + 27 * k);
  }
  HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, dir, "gt/lighting.txt"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc_sh_lighting_write(path, l), out);
out:
  hfc_sh_lighting_free(l);
  return rc;
}

/* ---------------------------------------------------------------------------------------- */
/* A sequence */

typedef struct seq_frame {
  float *pos, *normals; /* [3 nv] posed surface, final (wrinkles, lag) */
  double *landmarks;    /* [3 n_landmarks] */
  double *theta, *beta; /* parameters, for gt/params */
  double alpha[3], t[3], time, clip_time;
} seq_frame;

typedef struct seq_job {
  hfc__actor *a;
  const hfc_synth_opts *o;
  const hfc_synth_camera *cams;
  const hfc__backdrop *backdrops;
  const char *dir;
  int scan, n_frames;
  seq_frame *frames;
  /* per frame being rendered */
  int f;
  hfc__shadow shadow;
  float **depth; /* [n_cameras][w * h] nearest camera z per pixel (over its subsamples) */
  /* One supersampled rasteriser per worker thread, reused across frames: at 512 px and 3x3
   * SSAA each holds ~90 MB of per-pixel buffers, too much to allocate per image. */
  hfc_raster **rasters;
  int n_rasters;
} seq_job;

static void seq_frames_free(seq_frame *fr, int n) {
  if (!fr) return;
  for (int f = 0; f < n; f++) {
    free(fr[f].pos);
    free(fr[f].normals);
    free(fr[f].landmarks);
    free(fr[f].theta);
    free(fr[f].beta);
  }
  free(fr);
}

/* Evaluates every frame of the sequence in order (the skirt lag needs the previous frame). */
static int evaluate_sequence(hfc__actor *a, int scan, int n_frames, seq_frame *fr) {
  const hfc_synth_opts *o = a->o;
  size_t nv = a->nv, nl = a->ch->n_landmarks;
  frame_params p;
  double *lag = NULL, *world = NULL;
  int rc = params_alloc(a, &p);
  HFC_NEW_ARRAY(lag, 3 * nv);
  HFC_NEW_ARRAY(world, 3 * nv);
  if (rc < 0 || !lag || !world) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  int start = scan ? 0 : -LAG_WARMUP;
  double dt = 1.0 / o->fps;
  for (int f = start; f < n_frames; f++) {
    if (scan) {
      memset(p.theta, 0, a->n_dofs * sizeof *p.theta);
      memset(p.beta, 0, a->ch->n_blendshapes * sizeof *p.beta);
      memset(p.d, 0, 3 * nv * sizeof *p.d);
      /* Turntable: the scan frames fall between the cameras' azimuths. */
      double ang = 2 * M_PI * f / ((double)o->n_cameras * n_frames);
      p.alpha[0] = p.alpha[2] = 0;
      p.alpha[1] = ang;
      p.t[0] = p.t[2] = 0;
      p.t[1] = 0;
      p.time = p.clip_time = 0;
    } else {
      HFC_CHECK_GOTO(rc, performance_params(a, f * dt, &p), out);
      for (int k = 0; k < 3; k++) p.t[k] += a->shift[k];
      wrinkles(a, f * dt, p.d);
    }
    hfc_character_params cp = {p.theta, p.alpha, p.t, NULL, NULL, p.d, p.beta};
    HFC_CHECK_GOTO(rc, hfc_character_eval_run(a->ev, &cp, NULL, NULL), out);
    const double *Y = hfc_character_eval_vertices(a->ev);
    double lo = INFINITY;
    if (scan) /* feet on the floor */
      for (size_t i = 0; i < nv; i++) lo = Y[3 * i + 1] < lo ? Y[3 * i + 1] : lo;
    /* The lag filters the skirt's motion relative to the root joint (the pelvis), so that
     * walking does not leave the skirt behind: lag holds root-frame positions. */
    const double *G0 = hfc_character_eval_joints(a->ev);
    for (size_t i = 0; i < nv; i++) {
      double tau = a->lag_tau[i], q[3], v[3];
      double keep = (f > start && tau > 0) ? exp(-dt / tau) : 0.0;
      for (int c = 0; c < 3; c++) v[c] = Y[3 * i + c] - G0[4 * c + 3];
      for (int c = 0; c < 3; c++) q[c] = G0[c] * v[0] + G0[4 + c] * v[1] + G0[8 + c] * v[2];
      for (int c = 0; c < 3; c++) lag[3 * i + c] = keep > 0 ? q[c] + keep * (lag[3 * i + c] - q[c]) : q[c];
      for (int c = 0; c < 3; c++)
        world[3 * i + c] = G0[4 * c] * lag[3 * i] + G0[4 * c + 1] * lag[3 * i + 1] +
                           G0[4 * c + 2] * lag[3 * i + 2] + G0[4 * c + 3];
    }
    if (f < 0) continue;
    seq_frame *s = &fr[f];
    HFC_NEW_ARRAY(s->pos, 3 * nv);
    HFC_NEW_ARRAY(s->normals, 3 * nv);
    HFC_NEW_ARRAY(s->landmarks, 3 * (nl ? nl : 1));
    HFC_NEW_ARRAY(s->theta, a->n_dofs ? a->n_dofs : 1);
    HFC_NEW_ARRAY(s->beta, a->ch->n_blendshapes ? a->ch->n_blendshapes : 1);
    if (!s->pos || !s->normals || !s->landmarks || !s->theta || !s->beta)
      HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
    double dy = scan ? -lo : 0;
    for (size_t i = 0; i < nv; i++)
      for (int c = 0; c < 3; c++) s->pos[3 * i + c] = (float)(world[3 * i + c] + (c == 1 ? dy : 0));
    const double *L = hfc_character_eval_landmarks(a->ev);
    for (size_t l = 0; l < 3 * nl; l++) s->landmarks[l] = L[l] + (l % 3 == 1 ? dy : 0);
    memcpy(s->theta, p.theta, a->n_dofs * sizeof *p.theta);
    memcpy(s->beta, p.beta, a->ch->n_blendshapes * sizeof *p.beta);
    memcpy(s->alpha, p.alpha, sizeof s->alpha);
    memcpy(s->t, p.t, sizeof s->t);
    s->t[1] += dy;
    s->time = p.time;
    s->clip_time = p.clip_time;
    hfc_raster_mesh m = {nv, s->pos, NULL, a->n_tris, a->tris, NULL, NULL, NULL};
    HFC_CHECK_GOTO(rc, hfc_raster_vertex_normals(&m, s->normals), out);
  }
out:
  params_free(&p);
  free(lag);
  free(world);
  return rc;
}

static void camera_of(const hfc_synth_camera *c, hfc_raster_camera *rc) {
  rc->fx = c->fx;
  rc->fy = c->fy;
  rc->cx = c->cx;
  rc->cy = c->cy;
  memcpy(rc->R, c->R, sizeof rc->R);
  memcpy(rc->t, c->t, sizeof rc->t);
  rc->znear = HFC_RASTER_ZNEAR_DEFAULT;
}

/* OpenPose keypoints of one camera: projections of the landmarks (OpenPose's pixel
 * convention: the top-left pixel centre is (0, 0), so x = u - 0.5), Gaussian noise, and
 * confidences from a depth test against the rendered surface. */
static int write_keypoints(const seq_job *J, int k, const float *depth) {
  const hfc__actor *a = J->a;
  const hfc_synth_opts *o = J->o;
  const hfc_synth_camera *c = &J->cams[k];
  const seq_frame *s = &J->frames[J->f];
  int rc = HFC_OK;
  char path[4200];
  hfc_openpose_frame *fr = NULL;
  if (a->ch->n_landmarks < HFC_MAKEHUMAN_N_KEYPOINTS) return HFC_OK;
  HFC_CHECK_GOTO(rc, hfc_openpose_frame_create(1, &fr), out);
  hfc_openpose_person *pp = &fr->people[0];
  pp->n_pose_points = HFC_OPENPOSE_BODY25_POINTS;
  for (int q = 0; q < HFC_OPENPOSE_N_PARTS; q++) pp->present[q] = 1;
  hfc__rng r;
  hfc__rng_init(&r, o->seed, HFC__TAG_KEYPOINT, ((uint64_t)J->scan << 32) | (uint32_t)k,
                (uint64_t)J->f);
  for (int l = 0; l < HFC_MAKEHUMAN_N_KEYPOINTS; l++) {
    hfc_openpose_keypoint *kp =
        l < HFC_MAKEHUMAN_KP_LHAND   ? &pp->pose[l]
        : l < HFC_MAKEHUMAN_KP_RHAND ? &pp->hand_left[l - HFC_MAKEHUMAN_KP_LHAND]
        : l < HFC_MAKEHUMAN_KP_FACE  ? &pp->hand_right[l - HFC_MAKEHUMAN_KP_RHAND]
                                     : &pp->face[l - HFC_MAKEHUMAN_KP_FACE];
    double u1 = hfc__rng_uniform(&r), g1 = hfc__rng_gauss(&r), g2 = hfc__rng_gauss(&r);
    const double *X = s->landmarks + 3 * l;
    double uv[2], z = 0;
    for (int i = 0; i < 3; i++) z += c->R[6 + i] * X[i];
    z += c->t[2];
    if (hfc_synth_camera_project(c, X, uv) || uv[0] < 0 || uv[1] < 0 || uv[0] >= c->width ||
        uv[1] >= c->height) {
      kp->x = kp->y = kp->confidence = 0;
      continue;
    }
    float d = depth[(size_t)floor(uv[1]) * c->width + (size_t)floor(uv[0])];
    /* Joints lie inside the body: a landmark up to 10 cm behind the visible surface counts as
     * seen; further behind, something else is in front of it. */
    int visible = !(z > d + 0.10);
    double sigma = o->keypoint_noise * (visible ? 1.0 : 3.0);
    kp->x = (float)(uv[0] - 0.5 + sigma * g1);
    kp->y = (float)(uv[1] - 0.5 + sigma * g2);
    kp->confidence = (float)(visible ? 0.75 + 0.2 * u1 : 0.1 + 0.25 * u1);
  }
  HFC_CHECK_GOTO(rc, hfc__cam_frame_path(path, sizeof path, J->dir, "gt/keypoints", k, J->f,
                                         "_keypoints.json"),
                 out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc_openpose_write(path, fr), out);
out:
  hfc_openpose_frame_free(fr);
  return rc;
}

static int render_camera(void *ctx, int k) {
  seq_job *J = ctx;
  const hfc__actor *a = J->a;
  const hfc_synth_opts *o = J->o;
  const hfc_synth_camera *c = &J->cams[k];
  const seq_frame *s = &J->frames[J->f];
  int rc = HFC_OK, S = o->ssaa, W = c->width, H = c->height;
  hfc_image *fg = NULL, *bg = NULL, *img = NULL, *mask = NULL;
  char path[4200], label[64];
  snprintf(label, sizeof label, "frame %d camera %d", J->f, k);
  int tid = omp_get_thread_num();
  if (tid >= J->n_rasters) return hfc_error_set(HFC_EINTERNAL, "synth: thread %d out of range", tid);
  if (J->rasters[tid] && (hfc_raster_width(J->rasters[tid]) != S * W ||
                          hfc_raster_height(J->rasters[tid]) != S * H)) {
    hfc_raster_free(J->rasters[tid]);
    J->rasters[tid] = NULL;
  }
  if (!J->rasters[tid]) HFC_FORWARD_IF_ERROR(hfc_raster_create(S * W, S * H, &J->rasters[tid]));
  hfc_raster *r = J->rasters[tid];
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 4, HFC_PIXEL_F32, &fg), out);
  hfc_raster_camera cam;
  camera_of(c, &cam);
  hfc_raster_mesh m = {a->nv, s->pos, NULL, a->n_tris, a->tris, s->normals, NULL, a->corner_uvs};
  hfc_render_albedo al = {NULL, NULL, a->albedo, HFC_TEX_CLAMP};
  double sh[27];
  camera_sh(o, k, sh);
  HFC_CHECK_GOTO(rc, hfc_render_shaded(r, &m, &cam, &al, sh, S, fg, label), out);
  const float *dz = hfc_raster_depth(r);
  float *depth = J->depth[k];
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      float dmin = INFINITY;
      for (int sy = 0; sy < S; sy++)
        for (int sx = 0; sx < S; sx++) {
          float v = dz[(size_t)(S * y + sy) * (S * W) + (S * x + sx)];
          dmin = v < dmin ? v : dmin;
        }
      depth[(size_t)y * W + x] = dmin;
    }
  HFC_CHECK_GOTO(rc, hfc__backdrop_render(&J->backdrops[k], J->shadow.dark ? &J->shadow : NULL, &bg),
                 out);
  HFC_CHECK_GOTO(rc, hfc_render_composite(fg, bg, &img), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 1, HFC_PIXEL_U8, &mask), out);
  for (int y = 0; y < H; y++) {
    const float *frow = hfc_image_row(fg, y);
    uint8_t *mrow = hfc_image_row(mask, y);
    for (int x = 0; x < W; x++) mrow[x] = frow[4 * x + 3] >= 0.5f ? 255 : 0;
  }
  HFC_CHECK_GOTO(rc, hfc__defects_apply(img, o->blur, o->noise,
                                        hfc__hash(o->seed, HFC__TAG_ACTOR, (uint64_t)J->scan, 0), k,
                                        J->f),
                 out);
  HFC_CHECK_GOTO(rc, hfc__cam_frame_path(path, sizeof path, J->dir, "images", k, J->f, ".png"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc__write_rgb(path, img, o->jpeg_quality), out);
  HFC_CHECK_GOTO(rc, hfc__cam_frame_path(path, sizeof path, J->dir, "gt/masks", k, J->f, ".png"),
                 out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc_image_write(path, mask, NULL), out);
  HFC_CHECK_GOTO(rc, write_keypoints(J, k, depth), out);
out:
  hfc_image_free(fg);
  hfc_image_free(bg);
  hfc_image_free(img);
  hfc_image_free(mask);
  return rc;
}

static int frame_path(char *buf, size_t cap, const char *dir, const char *sub, int f,
                      const char *ext) {
  int n = snprintf(buf, cap, "%s/%s/%06d%s", dir, sub, f, ext);
  HFC_RETURN_ERROR_IF(n < 0 || (size_t)n >= cap, HFC_ERANGE, "%s: path too long", dir);
  return hfc_path_mkdirs_for(buf);
}

/* The posed surface as a triangle mesh with per-vertex normals and per-corner atlas UVs. */
static int write_mesh(const seq_job *J) {
  const hfc__actor *a = J->a;
  const seq_frame *s = &J->frames[J->f];
  char path[4200];
  hfc_mesh *m = NULL;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, frame_path(path, sizeof path, J->dir, "gt/meshes", J->f, ".ply"), out);
  HFC_CHECK_GOTO(rc, hfc_mesh_create(a->nv, a->n_tris, 3 * a->n_tris,
                                     HFC_MESH_NORMALS | HFC_MESH_FACE_TEXCOORDS, &m),
                 out);
  memcpy(m->positions, s->pos, 3 * a->nv * sizeof(float));
  memcpy(m->normals, s->normals, 3 * a->nv * sizeof(float));
  HFC_NEW_ARRAY(m->texcoords, 6 * a->n_tris);
  if (!m->texcoords) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  m->n_texcoords = 3 * a->n_tris;
  memcpy(m->texcoords, a->corner_uvs, 6 * a->n_tris * sizeof(float));
  for (size_t t = 0; t < a->n_tris; t++) {
    m->face_offsets[t + 1] = (uint32_t)(3 * (t + 1));
    for (int q = 0; q < 3; q++) {
      m->face_vertices[3 * t + q] = a->tris[3 * t + q];
      m->face_texcoords[3 * t + q] = (uint32_t)(3 * t + q);
    }
  }
  HFC_CHECK_GOTO(rc, hfc_ply_write(path, m, HFC_PLY_BINARY_LE), out);
out:
  hfc_mesh_free(m);
  return rc;
}

/* Surface samples (uniform by area) seen by at least two cameras: in front of the camera,
 * inside the image, and no further than 1 cm + 1% of the distance behind the rendered depth. */
static int write_points(const seq_job *J) {
  const hfc__actor *a = J->a;
  const hfc_synth_opts *o = J->o;
  const seq_frame *s = &J->frames[J->f];
  const size_t n_samples = 30000;
  int rc = HFC_OK;
  char path[4200];
  double *cdf = NULL;
  float *P = NULL, *N = NULL;
  uint8_t *C = NULL;
  hfc_mesh *m = NULL;
  size_t kept = 0, nt = a->n_tris;
  HFC_NEW_ARRAY(cdf, nt);
  HFC_NEW_ARRAY(P, 3 * n_samples);
  HFC_NEW_ARRAY(N, 3 * n_samples);
  HFC_NEW_ARRAY(C, 4 * n_samples);
  if (!cdf || !P || !N || !C) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  double total = 0;
  for (size_t t = 0; t < nt; t++) {
    const float *p0 = s->pos + 3 * a->tris[3 * t], *p1 = s->pos + 3 * a->tris[3 * t + 1],
                *p2 = s->pos + 3 * a->tris[3 * t + 2];
    double e1[3], e2[3], cr[3];
    for (int i = 0; i < 3; i++) e1[i] = p1[i] - p0[i], e2[i] = p2[i] - p0[i];
    cr[0] = e1[1] * e2[2] - e1[2] * e2[1];
    cr[1] = e1[2] * e2[0] - e1[0] * e2[2];
    cr[2] = e1[0] * e2[1] - e1[1] * e2[0];
    total += 0.5 * sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
    cdf[t] = total;
  }
  hfc__rng r;
  hfc__rng_init(&r, o->seed, HFC__TAG_POINTS, (uint64_t)J->scan, (uint64_t)J->f);
  for (size_t i = 0; i < n_samples && total > 0; i++) {
    double x = hfc__rng_uniform(&r) * total, r1 = sqrt(hfc__rng_uniform(&r)), r2 = hfc__rng_uniform(&r);
    size_t lo = 0, hi = nt - 1;
    while (lo < hi) {
      size_t mid = (lo + hi) / 2;
      if (cdf[mid] < x) lo = mid + 1; else hi = mid;
    }
    double b[3] = {1 - r1, r1 * (1 - r2), r1 * r2}, X[3] = {0, 0, 0}, Nn[3] = {0, 0, 0};
    float uv[2] = {0, 0};
    for (int q = 0; q < 3; q++) {
      uint32_t v = a->tris[3 * lo + q];
      for (int c = 0; c < 3; c++) {
        X[c] += b[q] * s->pos[3 * v + c];
        Nn[c] += b[q] * s->normals[3 * v + c];
      }
      uv[0] += (float)b[q] * a->corner_uvs[6 * lo + 2 * q];
      uv[1] += (float)b[q] * a->corner_uvs[6 * lo + 2 * q + 1];
    }
    int seen = 0;
    for (int k = 0; k < o->n_cameras && seen < 2; k++) {
      const hfc_synth_camera *c = &J->cams[k];
      double u[2], z = c->R[6] * X[0] + c->R[7] * X[1] + c->R[8] * X[2] + c->t[2];
      if (hfc_synth_camera_project(c, X, u) || u[0] < 0 || u[1] < 0 || u[0] >= c->width ||
          u[1] >= c->height)
        continue;
      float d = J->depth[k][(size_t)floor(u[1]) * c->width + (size_t)floor(u[0])];
      if (z <= d + 0.01 + 0.01 * z) seen++;
    }
    if (seen < 2) continue;
    double nn = sqrt(Nn[0] * Nn[0] + Nn[1] * Nn[1] + Nn[2] * Nn[2]);
    float rgb[4];
    hfc_render_texture_sample(a->albedo, uv[0], uv[1], HFC_TEX_CLAMP, rgb);
    for (int c = 0; c < 3; c++) {
      P[3 * kept + c] = (float)X[c];
      N[3 * kept + c] = (float)(nn > 0 ? Nn[c] / nn : 0);
      C[4 * kept + c] = (uint8_t)lround(fmin(1.0, fmax(0.0, rgb[c])) * 255);
    }
    C[4 * kept + 3] = 255;
    kept++;
  }
  HFC_CHECK_GOTO(rc, frame_path(path, sizeof path, J->dir, "gt/points", J->f, ".ply"), out);
  HFC_CHECK_GOTO(rc, hfc_mesh_create(kept, 0, 0, HFC_MESH_NORMALS | HFC_MESH_COLORS, &m), out);
  memcpy(m->positions, P, 3 * kept * sizeof(float));
  memcpy(m->normals, N, 3 * kept * sizeof(float));
  memcpy(m->colors, C, 4 * kept);
  HFC_CHECK_GOTO(rc, hfc_ply_write(path, m, HFC_PLY_BINARY_LE), out);
out:
  free(cdf);
  free(P);
  free(N);
  free(C);
  hfc_mesh_free(m);
  return rc;
}

static int write_params(const seq_job *J) {
  const hfc__actor *a = J->a;
  const hfc_synth_opts *o = J->o;
  const seq_frame *s = &J->frames[J->f];
  int rc = HFC_OK;
  char path[4200], *text = NULL;
  cJSON *root = cJSON_CreateObject();
  if (!root) return hfc_error_set(HFC_ENOMEM, "synth: out of memory");
  cJSON_AddNumberToObject(root, "frame", J->f);
  cJSON_AddNumberToObject(root, "time", s->time);
  cJSON_AddStringToObject(root, "sequence", J->scan ? "scan" : "performance");
  if (!J->scan) {
    cJSON_AddStringToObject(root, "clip", a->clip_label);
    cJSON_AddNumberToObject(root, "clip_time", s->clip_time);
  }
  cJSON_AddStringToObject(root, "skinning", "dqs");
  cJSON_AddItemToObject(root, "theta", cJSON_CreateDoubleArray(s->theta, (int)a->n_dofs));
  cJSON_AddItemToObject(root, "alpha", cJSON_CreateDoubleArray(s->alpha, 3));
  cJSON_AddItemToObject(root, "t", cJSON_CreateDoubleArray(s->t, 3));
  cJSON_AddItemToObject(root, "beta",
                        cJSON_CreateDoubleArray(s->beta, (int)a->ch->n_blendshapes));
  cJSON_AddItemToObject(root, "landmarks_3d",
                        cJSON_CreateDoubleArray(s->landmarks, (int)(3 * a->ch->n_landmarks)));
  cJSON *fx = cJSON_AddObjectToObject(root, "effects");
  if (fx) {
    cJSON_AddBoolToObject(fx, "wrinkles", !J->scan && o->wrinkles);
    cJSON_AddBoolToObject(fx, "skirt_lag", !J->scan && o->skirt_lag &&
                                               o->clothing == HFC_SYNTH_CLOTHING_SKIRT);
    cJSON_AddBoolToObject(fx, "expressions", !J->scan && o->expressions);
    cJSON_AddBoolToObject(fx, "fingers", !J->scan && o->fingers);
  }
  text = cJSON_PrintUnformatted(root);
  if (!text) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  HFC_CHECK_GOTO(rc, frame_path(path, sizeof path, J->dir, "gt/params", J->f, ".json"), out);
  size_t n = strlen(text);
  text[n] = '\n';
  rc = hfc_atomic_write_buffer(path, text, n + 1);
out:
  free(text);
  cJSON_Delete(root);
  return rc;
}

/* Names of the parameters (gt/params/names.json): DOF joint names, blendshapes, landmarks. */
static int write_names(const seq_job *J) {
  const hfc_character *c = J->a->ch;
  int rc = HFC_OK;
  char path[4200], *text = NULL;
  cJSON *root = cJSON_CreateObject(), *dofs = NULL, *bs = NULL, *lm = NULL;
  if (!root) return hfc_error_set(HFC_ENOMEM, "synth: out of memory");
  dofs = cJSON_AddArrayToObject(root, "theta");
  for (size_t j = 0; dofs && j < c->skeleton.n_joints; j++)
    for (uint32_t d = c->skeleton.dof_offsets[j]; d < c->skeleton.dof_offsets[j + 1]; d++) {
      char nm[HFC_CHARACTER_NAME_MAX + 8];
      snprintf(nm, sizeof nm, "%s.%u", c->skeleton.names[j], d - c->skeleton.dof_offsets[j]);
      cJSON_AddItemToArray(dofs, cJSON_CreateString(nm));
    }
  bs = cJSON_AddArrayToObject(root, "beta");
  for (size_t b = 0; bs && b < c->n_blendshapes; b++)
    cJSON_AddItemToArray(bs, cJSON_CreateString(c->blend_names[b]));
  lm = cJSON_AddArrayToObject(root, "landmarks_3d");
  for (size_t l = 0; lm && l < c->n_landmarks; l++)
    cJSON_AddItemToArray(lm, cJSON_CreateString(c->landmark_names[l]));
  text = cJSON_Print(root);
  if (!text) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, J->dir, "gt/params/names.json"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  size_t n = strlen(text);
  text[n] = '\n';
  rc = hfc_atomic_write_buffer(path, text, n + 1);
out:
  free(text);
  cJSON_Delete(root);
  return rc;
}

int hfc__actor_sequence(hfc__actor *a, const hfc_synth_opts *o, const hfc_synth_camera *cams,
                        const hfc__backdrop *backdrops, const char *dir, int scan) {
  int n = scan ? o->n_scan_frames : o->n_frames, rc = HFC_OK;
  seq_job J = {a, o, cams, backdrops, dir, scan, n, NULL, 0, {0, 0, NULL}, NULL, NULL, 0};
  char path[4200];
  HFC_NEW_ZEROED(J.frames, (size_t)n);
  HFC_NEW_ZEROED(J.depth, (size_t)o->n_cameras);
  J.n_rasters = omp_get_max_threads();
  HFC_NEW_ZEROED(J.rasters, (size_t)J.n_rasters);
  if (!J.frames || !J.depth || !J.rasters) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  for (int k = 0; k < o->n_cameras; k++) {
    HFC_NEW_ARRAY(J.depth[k], (size_t)cams[k].width * cams[k].height);
    if (!J.depth[k]) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  }
  HFC_CHECK_GOTO(rc, evaluate_sequence(a, scan, n, J.frames), out);
  HFC_CHECK_GOTO(rc, write_lighting(o, dir), out);
  HFC_CHECK_GOTO(rc, write_names(&J), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, dir, "gt/albedo.png"), out);
  HFC_CHECK_GOTO(rc, hfc_image_write(path, a->albedo, NULL), out);
  HFC_CHECK_GOTO(rc, write_character(a, dir), out);
  for (int f = 0; f < n; f++) {
    J.f = f;
    hfc__shadow_clear(&J.shadow);
    if (o->shadows) HFC_CHECK_GOTO(rc, hfc__shadow_build(J.frames[f].pos, a->nv, &J.shadow), out);
    HFC_CHECK_GOTO(rc, hfc__parallel_items(o->n_cameras, render_camera, &J), out);
    HFC_CHECK_GOTO(rc, write_mesh(&J), out);
    HFC_CHECK_GOTO(rc, write_points(&J), out);
    HFC_CHECK_GOTO(rc, write_params(&J), out);
  }
out:
  hfc__shadow_clear(&J.shadow);
  if (J.depth)
    for (int k = 0; k < o->n_cameras; k++) free(J.depth[k]);
  free(J.depth);
  if (J.rasters)
    for (int i = 0; i < J.n_rasters; i++) hfc_raster_free(J.rasters[i]);
  free(J.rasters);
  seq_frames_free(J.frames, n);
  return rc;
}
