/* Rigidity weights s_i from labels or from the albedo (formats and rules in hfc_rigidity.h). */
#include "rig/hfc_rigidity.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_rng.h"
#include "render/hfc_render.h"

#define MAX_CLUSTERS 16
/* Label and table files are small text; the cap keeps a wrong path from eating memory. */
#define MAX_FILE_BYTES ((size_t)256 << 20)

static const hfc_rigidity_entry DEFAULT_TABLE[] = {
    {"skirt", 5},   {"dress", 5},   {"loose", 5},    {"coat", 8},  {"shirt", 10},
    {"pants", 10},  {"tights", 15}, {"cloth", 10},   {"skin", 50}, {"hair", 100},
    {"face", 100},  {"hands", 100}, {"feet", 100},   {"shoes", 100},
};

int hfc_rigidity_table_default(hfc_rigidity_table **out) {
  size_t n = sizeof DEFAULT_TABLE / sizeof DEFAULT_TABLE[0];
  hfc_rigidity_table *t = NULL;
  *out = NULL;
  HFC_NEW_ZEROED(t, 1);
  if (t) HFC_NEW_ARRAY(t->entries, n);
  if (!t || !t->entries) {
    hfc_rigidity_table_free(t);
    return hfc_error_set(HFC_ENOMEM, "rigidity table: out of memory");
  }
  memcpy(t->entries, DEFAULT_TABLE, sizeof DEFAULT_TABLE);
  t->n_entries = n;
  *out = t;
  return 0;
}

void hfc_rigidity_table_free(hfc_rigidity_table *t) {
  if (!t) return;
  free(t->entries);
  free(t);
}

static long find_label(const hfc_rigidity_table *t, const char *label) {
  for (size_t i = 0; i < t->n_entries; i++)
    if (strcmp(t->entries[i].label, label) == 0) return (long)i;
  return -1;
}

int hfc_rigidity_table_lookup(const hfc_rigidity_table *t, const char *label, float *weight) {
  long i = find_label(t, label);
  HFC_RETURN_ERROR_IF(i < 0, HFC_EINVAL, "rigidity label '%s' is not in the table", label);
  *weight = t->entries[i].weight;
  return 0;
}

/* Line iterator over a buffer that need not be NUL-terminated: trims blanks and '#' comments
 * and copies the line (at most cap - 1 bytes; longer lines are reported). */
typedef struct line_iter {
  const char *p, *end;
  size_t line_no;
} line_iter;

/* 1: a non-empty line in buf; 0: end; -1: line too long. */
static int next_line(line_iter *it, char *buf, size_t cap) {
  while (it->p < it->end) {
    const char *s = it->p, *e = memchr(s, '\n', (size_t)(it->end - s));
    if (!e) e = it->end;
    it->p = e < it->end ? e + 1 : e;
    it->line_no++;
    const char *h = memchr(s, '#', (size_t)(e - s));
    if (h) e = h;
    while (s < e && isspace((unsigned char)*s)) s++;
    while (e > s && isspace((unsigned char)e[-1])) e--;
    if (s == e) continue;
    if ((size_t)(e - s) >= cap) return -1;
    memcpy(buf, s, (size_t)(e - s));
    buf[e - s] = '\0';
    return 1;
  }
  return 0;
}

static int label_ok(const char *s) {
  size_t n = strlen(s);
  if (n == 0 || n >= HFC_RIGIDITY_LABEL_MAX) return 0;
  for (size_t i = 0; i < n; i++) {
    unsigned char c = (unsigned char)s[i];
    if (!isalnum(c) && c != '_' && c != '.' && c != '-') return 0;
  }
  return 1;
}

/* Parses a finite number filling the whole token. */
static int parse_number(const char *s, double *v) {
  char *end = NULL;
  errno = 0;
  double x = strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !isfinite(x)) return 0;
  *v = x;
  return 1;
}

int hfc_rigidity_table_parse(hfc_rigidity_table *t, const void *buf, size_t n, const char *label) {
  line_iter it = {buf, (const char *)buf + n, 0};
  char line[256];
  int r;
  while ((r = next_line(&it, line, sizeof line)) != 0) {
    HFC_RETURN_ERROR_IF(r < 0, HFC_EFORMAT, "%s: line %zu is too long", label, it.line_no);
    char name[256], wtxt[256], extra[2];
    int got = sscanf(line, "%255s %255s %1s", name, wtxt, extra);
    HFC_RETURN_ERROR_IF(got != 2, HFC_EFORMAT,
                        "%s: line %zu: expected 'label weight', got '%s'", label, it.line_no,
                        line);
    HFC_RETURN_ERROR_IF(!label_ok(name), HFC_EFORMAT,
                        "%s: line %zu: bad label '%s' (1..63 of A-Z a-z 0-9 _ . -)", label,
                        it.line_no, name);
    double w;
    HFC_RETURN_ERROR_IF(!parse_number(wtxt, &w) || w < 0 || w > 3.4e38, HFC_EFORMAT,
                        "%s: line %zu: weight '%s' is not a finite number >= 0", label,
                        it.line_no, wtxt);
    long i = find_label(t, name);
    if (i < 0) {
      hfc_rigidity_entry *ne = hfc_realloc_array(t->entries, t->n_entries + 1, sizeof *ne);
      HFC_RETURN_ERROR_IF(!ne, HFC_ENOMEM, "%s: out of memory", label);
      t->entries = ne;
      i = (long)t->n_entries++;
      memset(&t->entries[i], 0, sizeof t->entries[i]);
      strcpy(t->entries[i].label, name);
    }
    t->entries[i].weight = (float)w;
  }
  return 0;
}

int hfc_rigidity_table_read(hfc_rigidity_table *t, const char *path) {
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, MAX_FILE_BYTES, &buf, &n));
  int rc = hfc_rigidity_table_parse(t, buf, n, path);
  free(buf);
  return rc;
}

int hfc_rigidity_labels_parse(const hfc_rigidity_table *t, const void *buf, size_t n,
                              const char *label, size_t n_vertices, float *s) {
  line_iter it = {buf, (const char *)buf + n, 0};
  char line[256];
  size_t count = 0;
  int r;
  while ((r = next_line(&it, line, sizeof line)) != 0) {
    HFC_RETURN_ERROR_IF(r < 0, HFC_EFORMAT, "%s: line %zu is too long", label, it.line_no);
    double v;
    float w;
    if (parse_number(line, &v)) {
      HFC_RETURN_ERROR_IF(v < 0 || v > 3.4e38, HFC_EFORMAT,
                          "%s: line %zu: rigidity %s is negative or too large", label,
                          it.line_no, line);
      w = (float)v;
    } else {
      long i = find_label(t, line);
      HFC_RETURN_ERROR_IF(i < 0, HFC_EFORMAT,
                          "%s: line %zu: label '%s' is not in the rigidity table", label,
                          it.line_no, line);
      w = t->entries[i].weight;
    }
    if (count < n_vertices) s[count] = w;
    count++;
  }
  HFC_RETURN_ERROR_IF(count != n_vertices, HFC_EMISMATCH,
                      "%s: %zu labels, but the mesh has %zu vertices", label, count, n_vertices);
  return 0;
}

int hfc_rigidity_labels_read(const hfc_rigidity_table *t, const char *path, size_t n_vertices,
                             float *s) {
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, MAX_FILE_BYTES, &buf, &n));
  int rc = hfc_rigidity_labels_parse(t, buf, n, path, n_vertices, s);
  free(buf);
  return rc;
}

void hfc_rigidity_albedo_opts_default(hfc_rigidity_albedo_opts *o) {
  o->n_clusters = 4;
  o->max_iterations = 50;
  o->seed = 1;
  o->cloth_label = "cloth";
  o->cluster_labels = NULL;
}

static double srgb_to_linear(double c) {
  return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static double lab_f(double t) {
  return t > 216.0 / 24389.0 ? cbrt(t) : (24389.0 / 27.0 * t + 16.0) / 116.0;
}

/* sRGB 0..1 -> CIE L*a*b*, D65. */
static void rgb_to_lab(const float rgb[3], double lab[3]) {
  double r = srgb_to_linear(rgb[0]), g = srgb_to_linear(rgb[1]), b = srgb_to_linear(rgb[2]);
  double X = (0.4124564 * r + 0.3575761 * g + 0.1804375 * b) / 0.95047;
  double Y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
  double Z = (0.0193339 * r + 0.1191920 * g + 0.9503041 * b) / 1.08883;
  double fx = lab_f(X), fy = lab_f(Y), fz = lab_f(Z);
  lab[0] = 116 * fy - 16;
  lab[1] = 500 * (fx - fy);
  lab[2] = 200 * (fy - fz);
}

static int skin_tone(const double rgb[3]) {
  double R = 255 * rgb[0], G = 255 * rgb[1], B = 255 * rgb[2];
  double cb = 128 - 0.168736 * R - 0.331264 * G + 0.5 * B;
  double cr = 128 + 0.5 * R - 0.418688 * G - 0.081312 * B;
  return cb >= 77 && cb <= 127 && cr >= 133 && cr <= 173;
}

static double dist2(const double *a, const double *b) {
  return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
         (a[2] - b[2]) * (a[2] - b[2]);
}

int hfc_rigidity_from_colors(const hfc_rigidity_table *t, const float *rgb, size_t n_vertices,
                             const hfc_rigidity_albedo_opts *opts, float *s, int32_t *cluster_of,
                             hfc_rigidity_clusters *info) {
  hfc_rigidity_albedo_opts o;
  if (opts)
    o = *opts;
  else
    hfc_rigidity_albedo_opts_default(&o);
  HFC_RETURN_ERROR_IF(o.n_clusters < 1 || o.n_clusters > MAX_CLUSTERS, HFC_EINVAL,
                      "rigidity from colours: %d clusters, expected 1..%d", o.n_clusters,
                      MAX_CLUSTERS);
  HFC_RETURN_ERROR_IF(o.max_iterations < 1, HFC_EINVAL,
                      "rigidity from colours: max_iterations %d, expected >= 1",
                      o.max_iterations);
  HFC_RETURN_ERROR_IF(n_vertices == 0, HFC_EINVAL, "rigidity from colours: no vertices");
  if (!o.cloth_label) o.cloth_label = "cloth";
  size_t n = n_vertices;
  int k = o.n_clusters;
  if ((size_t)k > n) k = (int)n;
  double *lab = NULL, *dmin = NULL;
  int32_t *asg = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(lab, 3 * n);
  HFC_NEW_ARRAY(dmin, n);
  HFC_NEW_ARRAY(asg, n);
  if (!lab || !dmin || !asg) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "rigidity: out of memory");
  for (size_t i = 0; i < n; i++) {
    float c[3];
    for (int j = 0; j < 3; j++) {
      double v = rgb[3 * i + j];
      if (!isfinite(v))
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "rigidity from colours: vertex %zu colour is not finite", i);
      c[j] = (float)(v < 0 ? 0 : v > 1 ? 1 : v);
    }
    rgb_to_lab(c, &lab[3 * i]);
  }
  /* k-means++ seeding with a fixed xoshiro stream */
  uint64_t st[4], sm = o.seed;
  for (int j = 0; j < 4; j++) st[j] = hfc_rng_splitmix64(&sm);
  double cent[MAX_CLUSTERS][3];
  size_t first = (size_t)(hfc_rng_unit(hfc_rng_xoshiro256(st)) * (double)n);
  if (first >= n) first = n - 1;
  memcpy(cent[0], &lab[3 * first], sizeof cent[0]);
  for (size_t i = 0; i < n; i++) dmin[i] = dist2(&lab[3 * i], cent[0]);
  for (int c = 1; c < k; c++) {
    double tot = 0;
    for (size_t i = 0; i < n; i++) tot += dmin[i];
    size_t pick = 0;
    if (tot > 0) {
      double r = hfc_rng_unit(hfc_rng_xoshiro256(st)) * tot, acc = 0;
      for (pick = 0; pick < n - 1; pick++) {
        acc += dmin[pick];
        if (acc > r) break;
      }
    }
    memcpy(cent[c], &lab[3 * pick], sizeof cent[c]);
    for (size_t i = 0; i < n; i++) {
      double d = dist2(&lab[3 * i], cent[c]);
      if (d < dmin[i]) dmin[i] = d;
    }
  }
  for (size_t i = 0; i < n; i++) asg[i] = -1;
  for (int iter = 0; iter < o.max_iterations; iter++) {
    size_t changed = 0;
    for (size_t i = 0; i < n; i++) {
      int best = 0;
      double bd = dist2(&lab[3 * i], cent[0]);
      for (int c = 1; c < k; c++) {
        double d = dist2(&lab[3 * i], cent[c]);
        if (d < bd) {
          bd = d;
          best = c;
        }
      }
      if (asg[i] != best) changed++;
      asg[i] = best;
    }
    if (changed == 0) break;
    double sum[MAX_CLUSTERS][3] = {{0}};
    size_t cnt[MAX_CLUSTERS] = {0};
    for (size_t i = 0; i < n; i++) {
      for (int j = 0; j < 3; j++) sum[asg[i]][j] += lab[3 * i + j];
      cnt[asg[i]]++;
    }
    for (int c = 0; c < k; c++)
      if (cnt[c])
        for (int j = 0; j < 3; j++) cent[c][j] = sum[c][j] / (double)cnt[c];
  }
  /* order clusters by decreasing L* of the centroid (ties: earlier cluster) */
  int order[MAX_CLUSTERS], rank[MAX_CLUSTERS];
  for (int c = 0; c < k; c++) order[c] = c;
  for (int a = 1; a < k; a++)
    for (int b = a; b > 0 && cent[order[b]][0] > cent[order[b - 1]][0]; b--) {
      int tmp = order[b];
      order[b] = order[b - 1];
      order[b - 1] = tmp;
    }
  for (int r = 0; r < k; r++) rank[order[r]] = r;
  hfc_rigidity_clusters ci;
  memset(&ci, 0, sizeof ci);
  ci.n_clusters = k;
  for (size_t i = 0; i < n; i++) {
    int r = rank[asg[i]];
    asg[i] = r;
    ci.count[r]++;
    for (int j = 0; j < 3; j++) ci.mean_rgb[r][j] += rgb[3 * i + j];
  }
  float cw[MAX_CLUSTERS];
  for (int r = 0; r < k; r++) {
    if (ci.count[r])
      for (int j = 0; j < 3; j++) ci.mean_rgb[r][j] /= (double)ci.count[r];
    ci.is_skin[r] = ci.count[r] > 0 && skin_tone(ci.mean_rgb[r]);
    const char *name = o.cluster_labels ? o.cluster_labels[r] : ci.is_skin[r] ? "skin" : o.cloth_label;
    if (!name || strlen(name) >= HFC_RIGIDITY_LABEL_MAX)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "rigidity from colours: cluster %d has no usable label", r);
    strcpy(ci.label[r], name);
    long e = find_label(t, name);
    if (e < 0)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "rigidity from colours: cluster %d label '%s' is not in the table", r, name);
    cw[r] = t->entries[e].weight;
  }
  for (size_t i = 0; i < n; i++) {
    s[i] = cw[asg[i]];
    if (cluster_of) cluster_of[i] = asg[i];
  }
  if (info) *info = ci;
out:
  free(lab);
  free(dmin);
  free(asg);
  return rc;
}

int hfc_rigidity_vertex_albedo(const hfc_character *c, float *rgb) {
  const hfc_mesh *m = c->mesh;
  HFC_RETURN_ERROR_IF(!m, HFC_EINVAL, "rigidity: character has no mesh");
  size_t n = m->n_vertices;
  if (m->colors) {
    for (size_t i = 0; i < n; i++)
      for (int j = 0; j < 3; j++) rgb[3 * i + j] = m->colors[4 * i + j] / 255.0f;
    return 0;
  }
  HFC_RETURN_ERROR_IF(!c->texture, HFC_EINVAL,
                      "rigidity: the character has neither vertex colours nor a texture");
  float *uv = NULL;
  HFC_NEW_ARRAY(uv, 2 * n);
  HFC_RETURN_ERROR_IF(!uv, HFC_ENOMEM, "rigidity: out of memory");
  for (size_t i = 0; i < 2 * n; i++) uv[i] = NAN;
  if (m->uvs) {
    memcpy(uv, m->uvs, 2 * n * sizeof *uv);
  } else if (m->face_texcoords && m->texcoords) {
    size_t nc = hfc_mesh_n_corners(m);
    for (size_t k = 0; k < nc; k++) {
      uint32_t v = m->face_vertices[k], tc = m->face_texcoords[k];
      if (tc == HFC_MESH_NONE || tc >= m->n_texcoords || !isnan(uv[2 * v])) continue;
      uv[2 * v] = m->texcoords[2 * tc];
      uv[2 * v + 1] = m->texcoords[2 * tc + 1];
    }
  } else {
    free(uv);
    return hfc_error_set(HFC_EINVAL, "rigidity: the character's texture has no UVs to sample");
  }
  for (size_t i = 0; i < n; i++) {
    float px[4] = {0.5f, 0.5f, 0.5f, 1};
    if (!isnan(uv[2 * i])) hfc_render_texture_sample(c->texture, uv[2 * i], uv[2 * i + 1], HFC_TEX_WRAP, px);
    if (c->texture->channels < 3) px[1] = px[2] = px[0];
    for (int j = 0; j < 3; j++) rgb[3 * i + j] = px[j];
  }
  free(uv);
  return 0;
}

int hfc_rigidity_from_albedo(hfc_character *c, const hfc_rigidity_table *t,
                             const hfc_rigidity_albedo_opts *opts, hfc_rigidity_clusters *info) {
  HFC_RETURN_ERROR_IF(!c->mesh, HFC_EINVAL, "rigidity: character has no mesh");
  size_t n = c->mesh->n_vertices;
  float *rgb = NULL, *s = NULL;
  int rc = 0;
  HFC_NEW_ARRAY(rgb, 3 * n);
  HFC_NEW_ARRAY(s, n);
  if (!rgb || !s) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "rigidity: out of memory");
  HFC_CHECK_GOTO(rc, hfc_rigidity_vertex_albedo(c, rgb), out);
  HFC_CHECK_GOTO(rc, hfc_rigidity_from_colors(t, rgb, n, opts, s, NULL, info), out);
  free(c->rigidity);
  c->rigidity = s;
  s = NULL;
out:
  free(rgb);
  free(s);
  return rc;
}
