/* Procedural green-screen frames (see hfc_greenscreen.h).
 *
 * Outline of hfc_greenscreen_render:
 *   1. Draw the scene from the seed: screen colours and lighting, floor line, the figure's
 *      proportions, pose, outfit, moving limbs.
 *   2. Label map: for every pixel centre at mid-shutter, the front-most part that contains it.
 *      Pixels near a label change, and every pixel that a moving part can reach, are
 *      supersampled (6x6 samples, each with its own shutter time); the others take the centre.
 *   3. Spill: strength falls off with the distance from the outline (chamfer distance on the
 *      label map) and grows toward the floor.
 *   4. Clean plate: wall and floor lighting, seam, fold, and shadows cast by the figure's
 *      silhouette (rendered at quarter resolution, blurred, projected onto wall and floor).
 *   5. I = alpha * F + (1 - alpha) * B, then Gaussian noise with variance a + b * I.
 * The figure is built from tapered capsules and ellipses in pixel units; the inside tests are
 * exact, so the coverage is exact up to the 36-sample quadrature that defines the ground truth. */
#include "image/hfc_greenscreen.h"
#include "core/hfc_rng.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---------------------------------------------------------------- random numbers */

/* xoshiro256** seeded with splitmix64 (Blackman & Vigna); our own, so frames do not depend on
 * the C library's rand(). */
typedef struct rng {
  uint64_t s[4];
} rng;

static void rng_seed(rng *r, uint64_t seed) {
  uint64_t x = seed;
  for (int i = 0; i < 4; i++) r->s[i] = hfc_rng_splitmix64(&x);
}

static uint64_t rng_u64(rng *r) { return hfc_rng_xoshiro256(r->s); }

static double rng_uni(rng *r) { return hfc_rng_unit(rng_u64(r)); }
static double rng_range(rng *r, double a, double b) { return a + (b - a) * rng_uni(r); }
static int rng_int(rng *r, int n) { return (int)(rng_uni(r) * n); }

static double rng_gauss(rng *r) {
  double u1 = rng_uni(r), u2 = rng_uni(r);
  if (u1 < 1e-300) u1 = 1e-300;
  return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

/* Lattice value noise in [0, 1]: hash of the integer corners, smoothstep interpolation. */
static double hash01(uint64_t seed, int64_t x, int64_t y) {
  uint64_t h = seed ^ ((uint64_t)x * 0x9e3779b97f4a7c15ULL) ^ ((uint64_t)y * 0xc2b2ae3d27d4eb4fULL);
  return hfc_rng_unit(hfc_rng_splitmix64(&h));
}

static double vnoise(uint64_t seed, double x, double y) {
  double fx = floor(x), fy = floor(y);
  int64_t ix = (int64_t)fx, iy = (int64_t)fy;
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  double a = hash01(seed, ix, iy), b = hash01(seed, ix + 1, iy);
  double c = hash01(seed, ix, iy + 1), d = hash01(seed, ix + 1, iy + 1);
  return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
}

static double fbm(uint64_t seed, double x, double y, int octaves) {
  double sum = 0, amp = 0.5, norm = 0;
  for (int o = 0; o < octaves; o++) {
    sum += amp * vnoise(seed + (uint64_t)o * 7919u, x, y);
    norm += amp;
    x *= 2.03;
    y *= 2.03;
    amp *= 0.5;
  }
  return sum / norm;
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
static double smoothstep(double a, double b, double x) {
  double t = clampd((x - a) / (b - a), 0, 1);
  return t * t * (3 - 2 * t);
}

/* ---------------------------------------------------------------- materials */

typedef enum tex_kind { TEX_FLAT, TEX_STRIPES, TEX_NOISE, TEX_HAIR, TEX_DENIM, TEX_CHECK } tex_kind;

typedef struct material {
  double c0[3], c1[3]; /* base colour and second colour (stripes, streaks) */
  tex_kind tex;
  double period;      /* stripe/check period in px */
  double dir[2];      /* stripe direction (unit) */
  double noise_amp;   /* relative brightness modulation */
  double noise_scale; /* px per noise cell */
  uint64_t seed;
} material;

/* Colour of material m at image point (x, y) (already moved back to the part's rest position),
 * with shading factor `shade` from the part's cross-section. */
static void material_eval(const material *m, double x, double y, double shade, double out[3]) {
  double mix = 0, mod = 1;
  switch (m->tex) {
    case TEX_FLAT:
      break;
    case TEX_STRIPES: {
      double s = sin(2 * M_PI * (x * m->dir[0] + y * m->dir[1]) / m->period);
      mix = smoothstep(-0.25, 0.25, s);
      break;
    }
    case TEX_CHECK: {
      double s = sin(2 * M_PI * (x * m->dir[0] + y * m->dir[1]) / m->period);
      double t = sin(2 * M_PI * (-x * m->dir[1] + y * m->dir[0]) / m->period);
      mix = 0.5 * (smoothstep(-0.3, 0.3, s) + smoothstep(-0.3, 0.3, t));
      break;
    }
    case TEX_HAIR: {
      /* streaks: noise stretched along the strand direction */
      double u = x * m->dir[0] + y * m->dir[1], v = -x * m->dir[1] + y * m->dir[0];
      mix = fbm(m->seed, u / (m->noise_scale * 6), v / (m->noise_scale * 0.5), 2);
      mix = smoothstep(0.35, 0.75, mix);
      break;
    }
    case TEX_DENIM: {
      double u = (x + y) / m->noise_scale, v = (x - y) / (m->noise_scale * 4);
      mix = 0.6 * fbm(m->seed, u, v, 2) + 0.4 * fbm(m->seed + 1, x / 40.0, y / 40.0, 2);
      break;
    }
    case TEX_NOISE:
      break;
  }
  if (m->noise_amp > 0)
    mod =
        1 + m->noise_amp * 2 * (fbm(m->seed + 99, x / m->noise_scale, y / m->noise_scale, 3) - 0.5);
  for (int c = 0; c < 3; c++) {
    double v = (m->c0[c] + (m->c1[c] - m->c0[c]) * mix) * mod * shade;
    out[c] = clampd(v, 0, 1);
  }
}

/* ---------------------------------------------------------------- parts */

typedef enum part_kind { PART_CAPSULE, PART_ELLIPSE } part_kind;

typedef struct part {
  part_kind kind;
  double ax, ay, bx, by, ra, rb; /* capsule: segment a-b, radius ra at a, rb at b */
  double cx, cy, rx, ry, cs, sn; /* ellipse: centre, radii, rotation */
  double vx, vy;                 /* displacement over the shutter; at time t in [-0.5, 0.5]
                                    the part sits at rest position + t * v */
  int mat;
  double x0, y0, x1, y1; /* bounding box over the shutter, 1 px margin */
} part;

#define MAX_PARTS 256
#define MAX_MATS 16

typedef struct scene {
  int32_t w, h;
  part parts[MAX_PARTS]; /* front to back: the first part containing a point colours it */
  int n_parts;
  material mats[MAX_MATS];
  int n_mats;
  int mat_skin, mat_hair;
  /* lighting and screen */
  double wall_rgb[3], floor_rgb[3];
  double grad_x, grad_y, vignette, blotch;
  double floor_y0, floor_slope, cove; /* floor line y = floor_y0 + floor_slope * (x - w/2) */
  double floor_grad;
  double seam_x, seam_slope, seam_w, seam_depth;
  double fold_x, fold_slope, fold_w, fold_amp;
  double feet_y, feet_x[2];
  double shadow_wall, shadow_floor, wall_dx, wall_dy, wall_blur, floor_sx, floor_sy;
  double spill_lambda, spill_floor;
  double light_x; /* key light side: -1 left, +1 right */
  uint64_t seed_bg;
} scene;

static void part_bbox(part *p) {
  double x0, y0, x1, y1;
  if (p->kind == PART_CAPSULE) {
    double r = p->ra > p->rb ? p->ra : p->rb;
    x0 = fmin(p->ax, p->bx) - r;
    x1 = fmax(p->ax, p->bx) + r;
    y0 = fmin(p->ay, p->by) - r;
    y1 = fmax(p->ay, p->by) + r;
  } else {
    double r = p->rx > p->ry ? p->rx : p->ry;
    x0 = p->cx - r;
    x1 = p->cx + r;
    y0 = p->cy - r;
    y1 = p->cy + r;
  }
  double hx = fabs(p->vx) * 0.5, hy = fabs(p->vy) * 0.5;
  p->x0 = x0 - hx - 1;
  p->x1 = x1 + hx + 1;
  p->y0 = y0 - hy - 1;
  p->y1 = y1 + hy + 1;
}

static part *add_capsule(scene *s, double ax, double ay, double bx, double by, double ra, double rb,
                         int mat) {
  if (s->n_parts >= MAX_PARTS) return NULL;
  part *p = &s->parts[s->n_parts++];
  memset(p, 0, sizeof *p);
  p->kind = PART_CAPSULE;
  p->ax = ax, p->ay = ay, p->bx = bx, p->by = by, p->ra = ra, p->rb = rb, p->mat = mat;
  return p;
}

static part *add_ellipse(scene *s, double cx, double cy, double rx, double ry, double angle,
                         int mat) {
  if (s->n_parts >= MAX_PARTS) return NULL;
  part *p = &s->parts[s->n_parts++];
  memset(p, 0, sizeof *p);
  p->kind = PART_ELLIPSE;
  p->cx = cx, p->cy = cy, p->rx = rx, p->ry = ry, p->cs = cos(angle), p->sn = sin(angle);
  p->mat = mat;
  return p;
}

/* Inside test at (x, y) and shutter time t. Returns the shading factor (> 0) when inside,
 * 0 when outside. Shading: a lit cylinder/ellipsoid cross-section, brighter toward the key
 * light side. */
static double part_inside(const part *p, double x, double y, double t, double light_x) {
  x -= t * p->vx;
  y -= t * p->vy;
  if (p->kind == PART_CAPSULE) {
    double ex = p->bx - p->ax, ey = p->by - p->ay;
    double px = x - p->ax, py = y - p->ay;
    double l2 = ex * ex + ey * ey;
    double hh = l2 > 0 ? clampd((px * ex + py * ey) / l2, 0, 1) : 0;
    double dx = px - hh * ex, dy = py - hh * ey;
    double r = p->ra + hh * (p->rb - p->ra);
    double d2 = dx * dx + dy * dy;
    if (d2 >= r * r) return 0;
    double u = sqrt(d2) / r;
    double side = (r > 0 ? dx / r : 0) * light_x; /* > 0 toward the light */
    return (0.72 + 0.28 * sqrt(1 - u * u)) * (1 + 0.08 * side);
  }
  double dx = x - p->cx, dy = y - p->cy;
  double lx = dx * p->cs + dy * p->sn, ly = -dx * p->sn + dy * p->cs;
  double k = (lx / p->rx) * (lx / p->rx) + (ly / p->ry) * (ly / p->ry);
  if (k >= 1) return 0;
  double side = dx / (p->rx > p->ry ? p->rx : p->ry) * light_x;
  return (0.75 + 0.25 * sqrt(1 - k)) * (1 + 0.08 * side);
}

/* ---------------------------------------------------------------- scene construction */

static int add_mat(scene *s, material m) {
  if (s->n_mats >= MAX_MATS) return 0;
  s->mats[s->n_mats] = m;
  return s->n_mats++;
}

static material mat_flat(double r, double g, double b, double noise_amp, double scale,
                         uint64_t seed) {
  material m;
  memset(&m, 0, sizeof m);
  m.c0[0] = m.c1[0] = r;
  m.c0[1] = m.c1[1] = g;
  m.c0[2] = m.c1[2] = b;
  m.tex = noise_amp > 0 ? TEX_NOISE : TEX_FLAT;
  m.noise_amp = noise_amp;
  m.noise_scale = scale;
  m.seed = seed;
  m.period = 10;
  m.dir[0] = 1;
  return m;
}

static void set_rgb(double *d, double r, double g, double b) {
  d[0] = r;
  d[1] = g;
  d[2] = b;
}

/* Random shirt for the plain outfit: stripes, checks or a noisy solid in non-green colours. */
static material random_shirt(rng *r, double px_scale) {
  static const double palette[][3] = {{0.80, 0.15, 0.15}, {0.92, 0.92, 0.90}, {0.15, 0.20, 0.55},
                                      {0.55, 0.55, 0.58}, {0.10, 0.10, 0.12}, {0.85, 0.55, 0.15},
                                      {0.60, 0.20, 0.45}, {0.95, 0.85, 0.30}, {0.30, 0.45, 0.80},
                                      {0.45, 0.25, 0.15}};
  int n = (int)(sizeof palette / sizeof palette[0]);
  int a = rng_int(r, n), b = rng_int(r, n - 1);
  if (b >= a) b++;
  material m =
      mat_flat(palette[a][0], palette[a][1], palette[a][2], 0.06, 9 * px_scale, rng_u64(r));
  set_rgb(m.c1, palette[b][0], palette[b][1], palette[b][2]);
  double kind = rng_uni(r);
  m.tex = kind < 0.45 ? TEX_STRIPES : (kind < 0.7 ? TEX_CHECK : TEX_NOISE);
  if (m.tex == TEX_NOISE) memcpy(m.c1, m.c0, sizeof m.c0);
  m.period = rng_range(r, 5, 16) * px_scale;
  double ang = rng_uni(r) < 0.5 ? rng_range(r, -0.3, 0.3) : M_PI / 2 + rng_range(r, -0.3, 0.3);
  m.dir[0] = cos(ang);
  m.dir[1] = sin(ang);
  return m;
}

typedef struct figure {
  double s;        /* body height in px */
  double cx, feet; /* centre x, feet y */
} figure;

/* Adds a hair strand: a chain of thin capsules from (x, y) going in direction ang, curling. */
static void add_strand(scene *s, rng *r, double x, double y, double ang, double len, double width,
                       int mat) {
  int n = 6 + rng_int(r, 5);
  double step = len / n, curl = rng_range(r, -0.25, 0.25);
  double rad = width * 0.5;
  for (int i = 0; i < n; i++) {
    double nx = x + step * cos(ang), ny = y + step * sin(ang);
    double r1 = rad * (1 - 0.35 * (double)(i + 1) / n);
    if (!add_capsule(s, x, y, nx, ny, rad, r1, mat)) return;
    rad = r1;
    x = nx;
    y = ny;
    ang += curl + rng_range(r, -0.08, 0.08);
  }
}

/* Builds the figure's parts in front-to-back order: hands and arms, head and hair, torso, legs. */
static void build_figure(scene *s, rng *r, const figure *f, int outfit, double blur_len) {
  double S = f->s, cx = f->cx, ft = f->feet;
  double px_scale = s->h / 384.0;
  uint64_t ms = rng_u64(r);

  /* skin, hair, clothing */
  static const double skins[][3] = {{0.92, 0.74, 0.62},
                                    {0.80, 0.60, 0.47},
                                    {0.62, 0.44, 0.33},
                                    {0.42, 0.28, 0.20},
                                    {0.95, 0.80, 0.70}};
  static const double hairs[][3] = {{0.08, 0.06, 0.05},
                                    {0.30, 0.20, 0.12},
                                    {0.55, 0.42, 0.25},
                                    {0.80, 0.68, 0.45},
                                    {0.45, 0.18, 0.08}};
  const double *sk = skins[rng_int(r, 5)];
  const double *hr = hairs[rng_int(r, 5)];
  material skin = mat_flat(sk[0], sk[1], sk[2], 0.05, 6 * px_scale, ms + 1);
  material hair = mat_flat(hr[0], hr[1], hr[2], 0.10, 3 * px_scale, ms + 2);
  hair.tex = TEX_HAIR;
  set_rgb(hair.c1, fmin(1, hr[0] * 1.6 + 0.05), fmin(1, hr[1] * 1.6 + 0.05),
          fmin(1, hr[2] * 1.6 + 0.04));
  hair.dir[0] = 0;
  hair.dir[1] = 1;
  hair.noise_scale = 1.5 * px_scale;
  material shirt, trousers, shoes = mat_flat(0.12, 0.10, 0.09, 0.08, 4 * px_scale, ms + 3);
  material cap;
  int has_cap = 0, long_sleeves = rng_uni(r) < 0.5;
  switch (outfit) {
    case HFC_GS_OUTFIT_DARK_GREEN:
      /* forest/hunter green, a darker green melange: close to a shadowed screen in chroma */
      shirt = mat_flat(rng_range(r, 0.10, 0.20), rng_range(r, 0.28, 0.38), rng_range(r, 0.14, 0.24),
                       0.10, 4 * px_scale, ms + 4);
      if (rng_uni(r) < 0.5) {
        shirt.tex = TEX_STRIPES;
        for (int c = 0; c < 3; c++) shirt.c1[c] = shirt.c0[c] * 0.7;
        shirt.period = rng_range(r, 6, 14) * px_scale;
        shirt.dir[0] = 0;
        shirt.dir[1] = 1;
      }
      long_sleeves = 1;
      trousers = mat_flat(0.12, 0.12, 0.14, 0.08, 5 * px_scale, ms + 5);
      break;
    case HFC_GS_OUTFIT_OLIVE:
      shirt = mat_flat(rng_range(r, 0.36, 0.46), rng_range(r, 0.38, 0.46), rng_range(r, 0.16, 0.24),
                       0.08, 5 * px_scale, ms + 4); /* olive jacket */
      trousers = mat_flat(rng_range(r, 0.55, 0.62), rng_range(r, 0.50, 0.56),
                          rng_range(r, 0.32, 0.38), 0.06, 5 * px_scale, ms + 5); /* khaki */
      trousers.tex = TEX_DENIM;
      trousers.noise_scale = 2 * px_scale;
      set_rgb(trousers.c1, trousers.c0[0] * 0.85, trousers.c0[1] * 0.85, trousers.c0[2] * 0.85);
      break;
    case HFC_GS_OUTFIT_TEAL:
      shirt = mat_flat(rng_range(r, 0.05, 0.15), rng_range(r, 0.45, 0.55), rng_range(r, 0.45, 0.55),
                       0.07, 5 * px_scale, ms + 4);
      trousers = mat_flat(0.18, 0.24, 0.42, 0.06, 5 * px_scale, ms + 5);
      trousers.tex = TEX_DENIM;
      trousers.noise_scale = 2 * px_scale;
      set_rgb(trousers.c1, 0.28, 0.34, 0.55);
      cap = mat_flat(0.08, 0.42, 0.40, 0.05, 4 * px_scale, ms + 6);
      has_cap = 1;
      break;
    default:
      shirt = random_shirt(r, px_scale);
      if (rng_uni(r) < 0.5) {
        trousers = mat_flat(0.18, 0.24, 0.42, 0.06, 5 * px_scale, ms + 5);
        trousers.tex = TEX_DENIM;
        trousers.noise_scale = 2 * px_scale;
        set_rgb(trousers.c1, 0.30, 0.36, 0.56);
      } else {
        double g = rng_range(r, 0.08, 0.35);
        trousers = mat_flat(g, g, g * 1.05, 0.08, 5 * px_scale, ms + 5);
      }
      break;
  }
  int m_skin = add_mat(s, skin), m_hair = add_mat(s, hair), m_shirt = add_mat(s, shirt);
  int m_trousers = add_mat(s, trousers), m_shoes = add_mat(s, shoes);
  int m_cap = has_cap ? add_mat(s, cap) : m_hair;
  s->mat_skin = m_skin;
  s->mat_hair = m_hair;

  /* skeleton (image y grows downward) */
  double top = ft - S;
  double head_cx = cx + rng_range(r, -0.01, 0.01) * S, head_cy = top + 0.075 * S;
  double head_rx = 0.052 * S, head_ry = 0.068 * S;
  double neck_y = top + 0.15 * S, sh_y = top + 0.19 * S, hip_y = top + 0.50 * S;
  double sh_half = 0.115 * S, hip_half = 0.065 * S;
  double ua = 0.165 * S, fa = 0.145 * S, th = 0.245 * S, sn = 0.235 * S;

  /* moving limbs: choose one arm (and sometimes a leg) */
  int moving_arm = blur_len > 0 ? rng_int(r, 2) : -1;
  int moving_leg = blur_len > 0 && rng_uni(r) < 0.4 ? rng_int(r, 2) : -1;
  double mv_ang = rng_range(r, 0, 2 * M_PI);
  double mvx = cos(mv_ang) * blur_len, mvy = sin(mv_ang) * blur_len;

  /* arms: 0 = image-left, 1 = image-right; angles measured from straight down, outward */
  double elbow[2][2], wrist[2][2], shoulder[2][2];
  int first_arm_part[2], last_arm_part[2];
  for (int a = 0; a < 2; a++) {
    double side = a == 0 ? -1 : 1;
    double sa = rng_range(r, 0.12, 1.15);
    double bend = rng_range(r, -0.3, 1.6) * (rng_uni(r) < 0.25 ? -1 : 1);
    double ea = sa + bend;
    shoulder[a][0] = cx + side * sh_half;
    shoulder[a][1] = sh_y + 0.01 * S;
    elbow[a][0] = shoulder[a][0] + side * sin(sa) * ua;
    elbow[a][1] = shoulder[a][1] + cos(sa) * ua;
    wrist[a][0] = elbow[a][0] + side * sin(ea) * fa;
    wrist[a][1] = elbow[a][1] + cos(ea) * fa;
  }

  /* front group: hands with fingers, forearms (arms are in front of the torso) */
  for (int a = 0; a < 2; a++) {
    double side = a == 0 ? -1 : 1;
    first_arm_part[a] = s->n_parts;
    double dx = wrist[a][0] - elbow[a][0], dy = wrist[a][1] - elbow[a][1];
    double dl = sqrt(dx * dx + dy * dy);
    dx /= dl;
    dy /= dl;
    double hand_len = 0.05 * S, hand_w = 0.024 * S;
    double hcx = wrist[a][0] + dx * hand_len * 0.55, hcy = wrist[a][1] + dy * hand_len * 0.55;
    /* fingers: four from the hand's end, fanned, plus a thumb */
    double fr = fmax(1.0, 0.0042 * S); /* radius: 2-3 px wide fingers at 384 px */
    for (int k = 0; k < 4; k++) {
      double spread = (k - 1.5) * 0.16 + rng_range(r, -0.05, 0.05);
      double fdx = dx * cos(spread) - dy * sin(spread), fdy = dx * sin(spread) + dy * cos(spread);
      double bx0 = hcx + dx * hand_len * 0.35 + (-dy) * (k - 1.5) * hand_w * 0.28;
      double by0 = hcy + dy * hand_len * 0.35 + (dx) * (k - 1.5) * hand_w * 0.28;
      double flen = (0.030 + 0.006 * (k == 1 || k == 2)) * S * rng_range(r, 0.85, 1.1);
      add_capsule(s, bx0, by0, bx0 + fdx * flen, by0 + fdy * flen, fr * 1.1, fr * 0.85, m_skin);
    }
    double ta = side * 0.9 * (rng_uni(r) < 0.5 ? 1 : -1);
    double tdx = dx * cos(ta) - dy * sin(ta), tdy = dx * sin(ta) + dy * cos(ta);
    add_capsule(s, hcx, hcy, hcx + tdx * 0.032 * S, hcy + tdy * 0.032 * S, fr * 1.3, fr, m_skin);
    add_ellipse(s, hcx, hcy, hand_len * 0.55, hand_w * 0.55, atan2(dy, dx), m_skin);
    int forearm_mat = long_sleeves ? m_shirt : m_skin;
    add_capsule(s, elbow[a][0], elbow[a][1], wrist[a][0], wrist[a][1], 0.027 * S, 0.019 * S,
                forearm_mat);
    if (long_sleeves) /* a skin wrist between sleeve and hand */
      add_capsule(s, wrist[a][0] - dx * 0.01 * S, wrist[a][1] - dy * 0.01 * S,
                  wrist[a][0] + dx * 0.015 * S, wrist[a][1] + dy * 0.015 * S, 0.017 * S, 0.016 * S,
                  m_skin);
    add_capsule(s, shoulder[a][0], shoulder[a][1], elbow[a][0], elbow[a][1], 0.036 * S, 0.028 * S,
                m_shirt);
    last_arm_part[a] = s->n_parts;
  }
  /* head, cap, hair strands, neck */
  if (has_cap)
    add_ellipse(s, head_cx, head_cy - 0.04 * S, head_rx * 1.12, head_ry * 0.55, 0, m_cap);
  /* fringe/hairline over the forehead */
  add_ellipse(s, head_cx, head_cy - 0.045 * S, head_rx * 1.02, head_ry * 0.45, 0, m_hair);
  add_ellipse(s, head_cx, head_cy, head_rx, head_ry, rng_range(r, -0.1, 0.1), m_skin);
  /* neck in front of long hair */
  add_capsule(s, cx, neck_y - 0.03 * S, cx, neck_y + 0.03 * S, 0.024 * S, 0.028 * S, m_skin);
  /* hair volume behind the head, slightly larger and longer */
  double hair_len = rng_range(r, 0.0, 0.09) * S;
  add_ellipse(s, head_cx, head_cy - 0.01 * S + hair_len * 0.5, head_rx * 1.15,
              head_ry * 1.05 + hair_len * 0.5, 0, m_hair);
  int n_strands = 8 + rng_int(r, 8);
  for (int k = 0; k < n_strands; k++) {
    double a0 = rng_range(r, -M_PI * 0.95, -M_PI * 0.05); /* upper half */
    double ex = head_rx * 1.1 * cos(a0), ey = (head_ry * 1.0) * sin(a0);
    double width = rng_range(r, 2.0, 3.0);
    double ang = a0 + rng_range(r, -0.5, 0.5);
    add_strand(s, r, head_cx + ex * 0.9, head_cy - 0.01 * S + ey * 0.9, ang,
               rng_range(r, 0.03, 0.08) * S, width, m_hair);
  }
  /* torso: shoulders, chest, belly, pelvis */
  add_capsule(s, cx - sh_half, sh_y + 0.012 * S, cx + sh_half, sh_y + 0.012 * S, 0.04 * S, 0.04 * S,
              m_shirt);
  add_capsule(s, cx, sh_y + 0.05 * S, cx, hip_y - 0.05 * S, 0.11 * S, 0.092 * S, m_shirt);
  add_ellipse(s, cx, hip_y, 0.105 * S, 0.06 * S, 0, m_trousers);
  /* legs */
  int first_leg_part[2], last_leg_part[2];
  for (int l = 0; l < 2; l++) {
    double side = l == 0 ? -1 : 1;
    first_leg_part[l] = s->n_parts;
    double hx = cx + side * hip_half, hy = hip_y + 0.01 * S;
    double la = side * rng_range(r, 0.0, 0.22);
    double kx = hx + sin(la) * th, ky = hy + cos(la) * th;
    double ax = kx + sin(la * 0.3) * sn * 0.2;
    double sdx = ax - kx, sdy = ft - 0.025 * S - ky;
    double sl = sqrt(sdx * sdx + sdy * sdy);
    double ankx = kx + sdx / sl * sn, anky = ky + sdy / sl * sn;
    s->feet_x[l] = ankx;
    add_capsule(s, ankx, anky, ankx + side * 0.055 * S, ft - 0.008 * S, 0.017 * S, 0.015 * S,
                m_shoes);
    add_capsule(s, kx, ky, ankx, anky, 0.04 * S, 0.029 * S, m_trousers);
    add_capsule(s, hx, hy, kx, ky, 0.058 * S, 0.042 * S, m_trousers);
    last_leg_part[l] = s->n_parts;
  }
  /* motion: the moving arm's parts translate, the hand fastest */
  if (moving_arm >= 0) {
    /* fingers, thumb and hand move fully, the forearm less, the upper arm least (a swing
     * about the shoulder approximated by translations) */
    int a = moving_arm, n = last_arm_part[a] - first_arm_part[a];
    for (int i = first_arm_part[a]; i < last_arm_part[a]; i++) {
      int k = i - first_arm_part[a];
      double fm = k <= 5 ? 1.0 : (k == 6 ? 0.7 : (k == n - 1 ? 0.35 : 0.85));
      s->parts[i].vx = mvx * fm;
      s->parts[i].vy = mvy * fm;
    }
  }
  if (moving_leg >= 0) {
    for (int i = first_leg_part[moving_leg]; i < last_leg_part[moving_leg]; i++) {
      double fm = i == first_leg_part[moving_leg] ? 0.8 : 0.5;
      s->parts[i].vx = mvx * fm * 0.7;
      s->parts[i].vy = mvy * fm * 0.3;
    }
  }
  for (int i = 0; i < s->n_parts; i++) part_bbox(&s->parts[i]);
}

/* ---------------------------------------------------------------- background */

static void background_at(const scene *s, double x, double y, double out[3], double *floor_w) {
  double W = s->w, H = s->h;
  double nx = x / W - 0.5, ny = y / H - 0.5;
  double r2 = nx * nx + ny * ny;
  double illum = (1 + s->grad_x * nx + s->grad_y * ny) * (1 - s->vignette * r2);
  illum *= 1 + s->blotch * (fbm(s->seed_bg, x / (0.18 * H), y / (0.18 * H), 3) - 0.5);
  /* seam: a thin darker line, slightly slanted */
  double dseam = (x - (s->seam_x + s->seam_slope * y)) / s->seam_w;
  double wall_mod = 1 - s->seam_depth * exp(-dseam * dseam);
  /* fold: a soft ridge, lit on one side and shaded on the other */
  double dfold = (x - (s->fold_x + s->fold_slope * y)) / s->fold_w;
  wall_mod *= 1 + s->fold_amp * 2.0 * dfold * exp(-dfold * dfold);
  double fy = s->floor_y0 + s->floor_slope * (x - W / 2);
  double w = smoothstep(fy - s->cove, fy + s->cove, y);
  double floor_mod = 1 + s->floor_grad * clampd((y - fy) / (H - fy + 1), 0, 1);
  for (int c = 0; c < 3; c++) {
    double wall = s->wall_rgb[c] * illum * wall_mod;
    double flo = s->floor_rgb[c] * illum * floor_mod;
    out[c] = wall + (flo - wall) * w;
  }
  *floor_w = w;
}

/* Separable Gaussian blur of a w x h float image in place (tmp has w*h floats). */
static void gauss_blur(float *img, float *tmp, int w, int h, double sigma) {
  int rad = (int)ceil(3 * sigma);
  if (rad < 1) return;
  double k[512];
  if (rad > 255) rad = 255;
  double sum = 0;
  for (int i = -rad; i <= rad; i++) sum += k[i + rad] = exp(-0.5 * i * i / (sigma * sigma));
  for (int i = 0; i <= 2 * rad; i++) k[i] /= sum;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      double v = 0;
      for (int i = -rad; i <= rad; i++) {
        int xx = x + i < 0 ? 0 : (x + i >= w ? w - 1 : x + i);
        v += k[i + rad] * img[(size_t)y * w + xx];
      }
      tmp[(size_t)y * w + x] = (float)v;
    }
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      double v = 0;
      for (int i = -rad; i <= rad; i++) {
        int yy = y + i < 0 ? 0 : (y + i >= h ? h - 1 : y + i);
        v += k[i + rad] * tmp[(size_t)yy * w + x];
      }
      img[(size_t)y * w + x] = (float)v;
    }
}

static float sample_bilinear(const float *img, int w, int h, double x, double y) {
  if (x < 0) x = 0;
  if (y < 0) y = 0;
  if (x > w - 1) x = w - 1;
  if (y > h - 1) y = h - 1;
  int x0 = (int)x, y0 = (int)y;
  int x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
  double tx = x - x0, ty = y - y0;
  double a = img[(size_t)y0 * w + x0], b = img[(size_t)y0 * w + x1];
  double c = img[(size_t)y1 * w + x0], d = img[(size_t)y1 * w + x1];
  return (float)((a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty);
}

/* ---------------------------------------------------------------- rendering */

/* Front-most part containing (x, y) at time t among the candidates; -1 if none. */
static int hit(const scene *s, const int *cand, int n_cand, double x, double y, double t,
               double *shade) {
  for (int k = 0; k < n_cand; k++) {
    const part *p = &s->parts[cand[k]];
    if (x < p->x0 || x > p->x1 || y < p->y0 || y > p->y1) continue;
    double sh = part_inside(p, x, y, t, s->light_x);
    if (sh > 0) {
      *shade = sh;
      return cand[k];
    }
  }
  return -1;
}

hfc_greenscreen_opts hfc_greenscreen_opts_default(void) {
  hfc_greenscreen_opts o;
  o.width = 384;
  o.height = 384;
  o.seed = 1;
  o.outfit = HFC_GS_OUTFIT_RANDOM;
  o.noise_sigma = -1;
  o.motion_blur = -1;
  o.spill = -1;
  o.shadows = -1;
  return o;
}

int hfc_greenscreen_opts_check(const hfc_greenscreen_opts *o) {
  HFC_RETURN_ERROR_IF(o->width < 64 || o->width > 16384 || o->height < 64 || o->height > 16384,
                      HFC_EINVAL, "greenscreen: size %dx%d is not in 64..16384", (int)o->width,
                      (int)o->height);
  HFC_RETURN_ERROR_IF(o->outfit < -1 || o->outfit >= HFC_GS_N_OUTFITS, HFC_EINVAL,
                      "greenscreen: outfit %d is not in -1..%d", o->outfit, HFC_GS_N_OUTFITS - 1);
  HFC_RETURN_ERROR_IF(!(o->noise_sigma <= 0.2), HFC_EINVAL,
                      "greenscreen: noise sigma %g is above 0.2", o->noise_sigma);
  HFC_RETURN_ERROR_IF(!(o->motion_blur <= 200), HFC_EINVAL,
                      "greenscreen: motion blur %g px is above 200", o->motion_blur);
  HFC_RETURN_ERROR_IF(!(o->spill <= 1), HFC_EINVAL, "greenscreen: spill %g is above 1", o->spill);
  HFC_RETURN_ERROR_IF(o->shadows > 1, HFC_EINVAL, "greenscreen: shadows must be -1, 0 or 1");
  return HFC_OK;
}

void hfc_greenscreen_frame_free(hfc_greenscreen_frame *f) {
  if (!f) return;
  hfc_image_free(f->image);
  hfc_image_free(f->alpha);
  hfc_image_free(f->foreground);
  hfc_image_free(f->background);
  memset(f, 0, sizeof *f);
}

static int cmp_float(const void *a, const void *b) {
  float x = *(const float *)a, y = *(const float *)b;
  return (x > y) - (x < y);
}

/* Draws the lighting, screen and figure placement; builds the parts. */
static void build_scene(scene *s, const hfc_greenscreen_opts *o, rng *r, double blur_len) {
  double W = s->w, H = s->h;
  /* chroma-key green with some variation in hue, saturation and exposure */
  double exposure = rng_range(r, 0.85, 1.1);
  set_rgb(s->wall_rgb, rng_range(r, 0.16, 0.30) * exposure, rng_range(r, 0.62, 0.76) * exposure,
          rng_range(r, 0.20, 0.34) * exposure);
  double fdark = rng_range(r, 0.58, 0.76);
  /* floor: painted with another batch and lit at a grazing angle: darker and yellower or bluer */
  double tint = rng_range(r, -0.05, 0.05);
  set_rgb(s->floor_rgb, (s->wall_rgb[0] + 0.04 + tint) * fdark, s->wall_rgb[1] * fdark,
          (s->wall_rgb[2] - tint) * fdark);
  s->grad_x = rng_range(r, -0.35, 0.35);
  s->grad_y = rng_range(r, -0.25, 0.15);
  s->vignette = rng_range(r, 0.3, 0.7);
  s->blotch = rng_range(r, 0.04, 0.10);
  s->floor_y0 = rng_range(r, 0.72, 0.80) * H;
  s->floor_slope = rng_range(r, -0.04, 0.04);
  s->cove = rng_range(r, 0.01, 0.03) * H;
  s->floor_grad = rng_range(r, -0.2, 0.15);
  s->seam_x = rng_range(r, 0.15, 0.85) * W;
  s->seam_slope = rng_range(r, -0.05, 0.05);
  s->seam_w = rng_range(r, 1.0, 2.5) * H / 384.0;
  s->seam_depth = rng_range(r, 0.05, 0.12);
  s->fold_x = rng_range(r, 0.1, 0.9) * W;
  s->fold_slope = rng_range(r, -0.3, 0.3);
  s->fold_w = rng_range(r, 6, 16) * H / 384.0;
  s->fold_amp = rng_range(r, 0.04, 0.09) * (rng_uni(r) < 0.5 ? -1 : 1);
  s->light_x = rng_uni(r) < 0.5 ? -1 : 1;
  s->seed_bg = rng_u64(r);
  s->spill_lambda = rng_range(r, 3, 8) * H / 384.0;
  s->spill_floor = rng_range(r, 0.2, 0.5);
  s->shadow_wall = rng_range(r, 0.12, 0.30);
  s->shadow_floor = rng_range(r, 0.30, 0.55);
  s->wall_dx = -s->light_x * rng_range(r, 0.04, 0.12) * W;
  s->wall_dy = rng_range(r, -0.03, 0.02) * H;
  s->wall_blur = rng_range(r, 4, 10) * H / 384.0;
  s->floor_sx = -s->light_x * rng_range(r, 0.3, 0.7);
  s->floor_sy = rng_range(r, 0.12, 0.3);

  figure f;
  s->feet_y = fmin(s->floor_y0 + rng_range(r, 0.10, 0.16) * H, 0.96 * H);
  f.feet = s->feet_y;
  f.s = s->feet_y - rng_range(r, 0.05, 0.09) * H;
  f.cx = rng_range(r, 0.42, 0.58) * W;
  int outfit = o->outfit;
  s->n_parts = 0;
  s->n_mats = 0;
  rng saved = *r;
  /* shrink the figure about its feet until it fits in the frame with a margin */
  for (int attempt = 0; attempt < 12; attempt++) {
    *r = saved;
    s->n_parts = 0;
    s->n_mats = 0;
    build_figure(s, r, &f, outfit, blur_len);
    double x0 = 1e30, x1 = -1e30, y0 = 1e30;
    for (int i = 0; i < s->n_parts; i++) {
      x0 = fmin(x0, s->parts[i].x0);
      x1 = fmax(x1, s->parts[i].x1);
      y0 = fmin(y0, s->parts[i].y0);
    }
    double m = 0.03 * W;
    if (x0 >= m && x1 <= W - m && y0 >= 0.02 * H) break;
    f.s *= 0.92;
  }
}

int hfc_greenscreen_render(const hfc_greenscreen_opts *o, hfc_greenscreen_frame *out) {
  memset(out, 0, sizeof *out);
  HFC_FORWARD_IF_ERROR(hfc_greenscreen_opts_check(o));
  int rc = HFC_OK;
  const int32_t W = o->width, H = o->height;
  scene *s = NULL;
  int16_t *label = NULL;
  uint8_t *ss = NULL;
  float *dist = NULL, *lo = NULL, *lo_wall = NULL, *lo_near = NULL, *lo_far = NULL, *tmp = NULL;
  float *border = NULL;
  int *cand = NULL;
  size_t npix = (size_t)W * (size_t)H;

  rng r;
  rng_seed(&r, o->seed ^ 0x6873ca1eULL);
  double px_scale = H / 384.0;
  /* Resolve the drawn parameters first, in a fixed order, so that a frame's look does not
   * change when one parameter is given explicitly. */
  int outfit = rng_int(&r, HFC_GS_N_OUTFITS);
  double noise = rng_range(&r, 0.006, 0.016);
  double blur = rng_uni(&r) < 0.6 ? rng_range(&r, 4, 14) * px_scale : 0;
  double spill = rng_range(&r, 0.15, 0.5);
  if (o->outfit >= 0) outfit = o->outfit;
  if (o->noise_sigma >= 0) noise = o->noise_sigma;
  if (o->motion_blur >= 0) blur = o->motion_blur;
  if (o->spill >= 0) spill = o->spill;
  int shadows = o->shadows >= 0 ? o->shadows : 1;

  s = calloc(1, sizeof *s);
  if (!s) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  s->w = W;
  s->h = H;
  hfc_greenscreen_opts oo = *o;
  oo.outfit = outfit;
  build_scene(s, &oo, &r, blur);

  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 3, HFC_PIXEL_F32, &out->image), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 1, HFC_PIXEL_F32, &out->alpha), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 3, HFC_PIXEL_F32, &out->foreground), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(W, H, 3, HFC_PIXEL_F32, &out->background), out);
  if (!HFC_NEW_ARRAY(label, npix) || !HFC_NEW_ZEROED(ss, npix) || !HFC_NEW_ARRAY(dist, npix) ||
      !HFC_NEW_ARRAY(cand, MAX_PARTS)) {
    rc = HFC_ENOMEM;
    goto out;
  }

  /* 2. label map at pixel centres, mid-shutter */
  for (int32_t y = 0; y < H; y++) {
    int n_cand = 0;
    double py = y + 0.5;
    for (int i = 0; i < s->n_parts; i++)
      if (py >= s->parts[i].y0 && py <= s->parts[i].y1) cand[n_cand++] = i;
    for (int32_t x = 0; x < W; x++) {
      double sh;
      label[(size_t)y * W + x] = (int16_t)hit(s, cand, n_cand, x + 0.5, py, 0, &sh);
    }
  }
  /* supersampling flags: 2 px around label changes, and the boxes of moving parts */
  for (int32_t y = 0; y < H; y++)
    for (int32_t x = 0; x < W; x++) {
      int16_t l = label[(size_t)y * W + x];
      int edge = (x + 1 < W && label[(size_t)y * W + x + 1] != l) ||
                 (y + 1 < H && label[(size_t)(y + 1) * W + x] != l);
      if (!edge) continue;
      for (int dy = -2; dy <= 3; dy++)
        for (int dx = -2; dx <= 3; dx++) {
          int32_t xx = x + dx, yy = y + dy;
          if (xx >= 0 && yy >= 0 && xx < W && yy < H) ss[(size_t)yy * W + xx] = 1;
        }
    }
  for (int i = 0; i < s->n_parts; i++) {
    const part *p = &s->parts[i];
    if (p->vx == 0 && p->vy == 0) continue;
    int32_t xa = (int32_t)fmax(0, floor(p->x0) - 1), xb = (int32_t)fmin(W - 1, ceil(p->x1) + 1);
    int32_t ya = (int32_t)fmax(0, floor(p->y0) - 1), yb = (int32_t)fmin(H - 1, ceil(p->y1) + 1);
    for (int32_t y = ya; y <= yb; y++)
      for (int32_t x = xa; x <= xb; x++) ss[(size_t)y * W + x] = 1;
  }

  /* 3. distance (px) from each figure pixel to the nearest background pixel centre:
   * two-pass 3-4 chamfer, /3 */
  for (size_t i = 0; i < npix; i++) dist[i] = label[i] >= 0 ? 1e9f : 0;
  for (int32_t y = 0; y < H; y++)
    for (int32_t x = 0; x < W; x++) {
      float *d = &dist[(size_t)y * W + x];
      if (*d == 0) continue;
      if (x > 0) *d = fminf(*d, d[-1] + 3);
      if (y > 0) {
        *d = fminf(*d, d[-W] + 3);
        if (x > 0) *d = fminf(*d, d[-W - 1] + 4);
        if (x + 1 < W) *d = fminf(*d, d[-W + 1] + 4);
      }
    }
  for (int32_t y = H - 1; y >= 0; y--)
    for (int32_t x = W - 1; x >= 0; x--) {
      float *d = &dist[(size_t)y * W + x];
      if (*d == 0) continue;
      if (x + 1 < W) *d = fminf(*d, d[1] + 3);
      if (y + 1 < H) {
        *d = fminf(*d, d[W] + 3);
        if (x + 1 < W) *d = fminf(*d, d[W + 1] + 4);
        if (x > 0) *d = fminf(*d, d[W - 1] + 4);
      }
    }

  /* 4. shadow maps: silhouette at quarter resolution, blurred */
  int lw = (W + 3) / 4, lh = (H + 3) / 4;
  size_t lpix = (size_t)lw * lh;
  if (!HFC_NEW_ZEROED(lo, lpix) || !HFC_NEW_ARRAY(lo_wall, lpix) || !HFC_NEW_ARRAY(lo_near, lpix) ||
      !HFC_NEW_ARRAY(lo_far, lpix) || !HFC_NEW_ARRAY(tmp, lpix)) {
    rc = HFC_ENOMEM;
    goto out;
  }
  for (int32_t y = 0; y < H; y++)
    for (int32_t x = 0; x < W; x++)
      if (label[(size_t)y * W + x] >= 0) lo[(size_t)(y / 4) * lw + x / 4] += 1.0f / 16;
  memcpy(lo_wall, lo, lpix * sizeof *lo);
  memcpy(lo_near, lo, lpix * sizeof *lo);
  memcpy(lo_far, lo, lpix * sizeof *lo);
  gauss_blur(lo_wall, tmp, lw, lh, s->wall_blur / 4);
  gauss_blur(lo_near, tmp, lw, lh, 1.5 * px_scale / 4 + 0.3);
  gauss_blur(lo_far, tmp, lw, lh, 12 * px_scale / 4);

  /* 5. compose */
  float *img = out->image->data, *al = out->alpha->data;
  float *fg = out->foreground->data, *bg = out->background->data;
  double h_blur = 0.08 * H; /* body height over which the floor shadow goes from sharp to soft */
  for (int32_t y = 0; y < H; y++) {
    int n_cand = 0;
    for (int i = 0; i < s->n_parts; i++)
      if (y + 1.0 >= s->parts[i].y0 && y <= s->parts[i].y1) cand[n_cand++] = i;
    for (int32_t x = 0; x < W; x++) {
      size_t i = (size_t)y * W + x;
      double px = x + 0.5, py = y + 0.5;
      double B[3], fw;
      background_at(s, px, py, B, &fw);
      if (shadows) {
        double sw = sample_bilinear(lo_wall, lw, lh, (px - s->wall_dx) / 4 - 0.5,
                                    (py - s->wall_dy) / 4 - 0.5);
        double sf = 0;
        double hgt = (s->feet_y - py) / s->floor_sy; /* height of the body point shadowing here */
        if (hgt > 0) {
          double bx = px - hgt * s->floor_sx, by = s->feet_y - hgt;
          double near = sample_bilinear(lo_near, lw, lh, bx / 4 - 0.5, by / 4 - 0.5);
          double far = sample_bilinear(lo_far, lw, lh, bx / 4 - 0.5, by / 4 - 0.5);
          double t = clampd(hgt / h_blur, 0, 1);
          sf = (near + (far - near) * t) * smoothstep(0, 3 * px_scale, hgt);
        }
        for (int l = 0; l < 2; l++) { /* contact shadows under the shoes */
          double dx = (px - s->feet_x[l] - 0.02 * H * (l ? 1 : -1)) / (0.05 * H);
          double dy = (py - s->feet_y) / (0.012 * H);
          sf = fmax(sf, 0.8 * exp(-(dx * dx + dy * dy)));
        }
        double dark = 1 - s->shadow_wall * sw * (1 - fw) - s->shadow_floor * sf * fw;
        for (int c = 0; c < 3; c++) B[c] *= dark;
      }
      double F[3] = {0, 0, 0}, a = 0;
      if (ss[i]) {
        int n_hit = 0;
        double acc[3] = {0, 0, 0};
        for (int k = 0; k < 36; k++) {
          double sx = x + ((k % 6) + 0.5) / 6.0, sy = y + ((k / 6) + 0.5) / 6.0;
          int tk = (k * 7 + x * 3 + y * 5) % 36;
          double t = (tk + 0.5) / 36.0 - 0.5;
          double sh;
          int p = hit(s, cand, n_cand, sx, sy, t, &sh);
          if (p < 0) continue;
          double c3[3];
          const part *pp = &s->parts[p];
          material_eval(&s->mats[pp->mat], sx - t * pp->vx, sy - t * pp->vy, sh, c3);
          for (int c = 0; c < 3; c++) acc[c] += c3[c];
          n_hit++;
        }
        a = n_hit / 36.0;
        if (n_hit)
          for (int c = 0; c < 3; c++) F[c] = acc[c] / n_hit;
      } else if (label[i] >= 0) {
        const part *pp = &s->parts[label[i]];
        double sh = part_inside(pp, px, py, 0, s->light_x);
        material_eval(&s->mats[pp->mat], px, py, sh, F);
        a = 1;
      }
      if (a > 0) {
        /* spill: screen light bounced onto the figure, strongest at the outline (grazing
         * angles, light wrap), plus floor bounce on the lower body and a weak ambient part */
        double d = dist[i] / 3.0;
        double sp =
            spill * (0.55 * exp(-d / s->spill_lambda) + 0.06 +
                     s->spill_floor * 0.5 * smoothstep(s->floor_y0 - 0.25 * H, s->feet_y, py));
        double kn = s->wall_rgb[1];
        for (int c = 0; c < 3; c++) {
          double light = s->wall_rgb[c] / kn; /* screen colour, green = 1 */
          F[c] = clampd(F[c] + sp * light * (0.7 * F[c] + 0.12), 0, 1);
        }
      }
      for (int c = 0; c < 3; c++) {
        fg[i * 3 + c] = (float)(a > 0 ? F[c] : 0);
        bg[i * 3 + c] = (float)B[c];
        img[i * 3 + c] = (float)(a * F[c] + (1 - a) * B[c]);
      }
      al[i] = (float)a;
    }
  }

  /* sensor noise: read noise plus shot noise; noise is the std at mid-grey */
  {
    rng nr;
    rng_seed(&nr, o->seed * 0x9e3779b97f4a7c15ULL + 17);
    double var_read = 0.3 * noise * noise, var_shot = 0.7 * noise * noise / 0.5;
    for (size_t i = 0; i < npix * 3; i++) {
      double v = img[i];
      double sd = sqrt(var_read + var_shot * v);
      img[i] = (float)clampd(v + sd * rng_gauss(&nr), 0, 1);
    }
  }

  /* true key colour: median of B over the 2-px border where the figure is absent */
  {
    size_t nb_max = (size_t)(2 * W + 2 * H) * 2;
    if (!HFC_NEW_ARRAY(border, nb_max)) {
      rc = HFC_ENOMEM;
      goto out;
    }
    for (int c = 0; c < 3; c++) {
      size_t nb = 0;
      for (int32_t y = 0; y < H; y++)
        for (int32_t x = 0; x < W; x++) {
          if (!(x < 2 || y < 2 || x >= W - 2 || y >= H - 2)) continue;
          size_t i = (size_t)y * W + x;
          if (al[i] == 0 && nb < nb_max) border[nb++] = bg[i * 3 + c];
        }
      if (nb) {
        qsort(border, nb, sizeof *border, cmp_float);
        out->key_rgb[c] = border[nb / 2];
      } else {
        out->key_rgb[c] = (float)s->wall_rgb[c];
      }
    }
  }
  out->outfit = outfit;
  out->noise_sigma = noise;
  out->motion_blur = blur;
  out->spill = spill;
  out->shadows = shadows;

out:
  if (rc < 0) hfc_greenscreen_frame_free(out);
  free(s);
  free(label);
  free(ss);
  free(dist);
  free(lo);
  free(lo_wall);
  free(lo_near);
  free(lo_far);
  free(tmp);
  free(border);
  free(cand);
  return rc;
}
