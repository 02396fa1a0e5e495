/* SH shading with analytic Jacobians, and the lighting text file. */
#include "render/hfc_sh.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_textscan.h"

void hfc_sh_basis(const double n[3], double y[9], double dy_dn[27]) {
  double x = n[0], yy = n[1], z = n[2];
  y[0] = 1.0;
  y[1] = yy;
  y[2] = z;
  y[3] = x;
  y[4] = x * yy;
  y[5] = yy * z;
  y[6] = 3.0 * z * z - 1.0;
  y[7] = x * z;
  y[8] = x * x - yy * yy;
  if (dy_dn) {
    const double J[27] = {0, 0, 0,  0,     1, 0,  0, 0, 1, 1, 0, 0,     yy, x,
                          0, 0, z, yy, 0, 0, 6 * z, z, 0, x, 2 * x, -2 * yy, 0};
    memcpy(dy_dn, J, sizeof J);
  }
}

/* Unit normal of n_raw and its length; 0 on a zero or non-finite input. */
static int normalise(const double r[3], double n[3], double *len) {
  double l = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  if (!(l > 0) || !isfinite(l)) return 0;
  for (int k = 0; k < 3; k++) n[k] = r[k] / l;
  *len = l;
  return 1;
}

int hfc_sh_shade(const double coeffs[27], const double n_raw[3], double shade[3]) {
  double n[3], l, y[9];
  if (!normalise(n_raw, n, &l)) {
    shade[0] = shade[1] = shade[2] = NAN;
    return 1;
  }
  hfc_sh_basis(n, y, NULL);
  for (int c = 0; c < 3; c++) {
    double s = 0;
    for (int k = 0; k < 9; k++) s += coeffs[9 * c + k] * y[k];
    shade[c] = s;
  }
  return 0;
}

int hfc_sh_color(const double coeffs[27], const double n_raw[3], const double albedo[3],
                 double color[3], double J_coeffs[81], double J_normal[9], double J_albedo[9]) {
  double n[3], l, y[9], dy[27];
  if (!normalise(n_raw, n, &l)) {
    color[0] = color[1] = color[2] = NAN;
    return 1;
  }
  hfc_sh_basis(n, y, dy);
  double shade[3], ds_dn[9]; /* ds_dn[3c + j] = dshade_c / dn_j */
  for (int c = 0; c < 3; c++) {
    double s = 0, g[3] = {0, 0, 0};
    for (int k = 0; k < 9; k++) {
      double ck = coeffs[9 * c + k];
      s += ck * y[k];
      for (int j = 0; j < 3; j++) g[j] += ck * dy[3 * k + j];
    }
    shade[c] = s;
    for (int j = 0; j < 3; j++) ds_dn[3 * c + j] = g[j];
    color[c] = albedo[c] * s;
  }
  if (J_coeffs) {
    memset(J_coeffs, 0, 81 * sizeof(double));
    for (int c = 0; c < 3; c++)
      for (int k = 0; k < 9; k++) J_coeffs[27 * c + 9 * c + k] = albedo[c] * y[k];
  }
  if (J_normal) {
    /* dn/dr = (I - n n^T) / |r| */
    for (int c = 0; c < 3; c++) {
      const double *g = ds_dn + 3 * c;
      double gn = g[0] * n[0] + g[1] * n[1] + g[2] * n[2];
      for (int j = 0; j < 3; j++) J_normal[3 * c + j] = albedo[c] * (g[j] - gn * n[j]) / l;
    }
  }
  if (J_albedo) {
    memset(J_albedo, 0, 9 * sizeof(double));
    for (int c = 0; c < 3; c++) J_albedo[4 * c] = shade[c];
  }
  return 0;
}

int hfc_sh_lighting_create(size_t n_cameras, hfc_sh_lighting **out) {
  *out = NULL;
  hfc_sh_lighting *l = hfc_calloc_array(1, sizeof *l);
  if (!l) return HFC_ENOMEM;
  l->n_cameras = n_cameras;
  HFC_NEW_ZEROED(l->camera_ids, n_cameras);
  l->coeffs = hfc_calloc_array(n_cameras, HFC_SH_N_COEFFS * sizeof(double));
  if (!l->camera_ids || !l->coeffs) {
    hfc_sh_lighting_free(l);
    return HFC_ENOMEM;
  }
  *out = l;
  return 0;
}

void hfc_sh_lighting_free(hfc_sh_lighting *l) {
  if (!l) return;
  free(l->camera_ids);
  free(l->coeffs);
  free(l);
}

long hfc_sh_lighting_find(const hfc_sh_lighting *l, uint32_t camera_id) {
  for (size_t i = 0; i < l->n_cameras; i++)
    if (l->camera_ids[i] == camera_id) return (long)i;
  return -1;
}

const double *hfc_sh_lighting_get(const hfc_sh_lighting *l, uint32_t camera_id) {
  long i = hfc_sh_lighting_find(l, camera_id);
  return i < 0 ? NULL : l->coeffs + HFC_SH_N_COEFFS * (size_t)i;
}

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

static int cmp_u32(const void *a, const void *b) {
  uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
  return (x > y) - (x < y);
}

/* 0 when the ids are unique; otherwise HFC_EFORMAT naming the first duplicate. */
static int check_unique(const uint32_t *ids, size_t n, const char *label) {
  if (n < 2) return 0;
  uint32_t *s = hfc_malloc_array(n, sizeof *s);
  if (!s) return hfc__enomem_name_file(HFC_ENOMEM, label);
  memcpy(s, ids, n * sizeof *s);
  qsort(s, n, sizeof *s, cmp_u32);
  int rc = 0;
  for (size_t i = 1; i < n; i++)
    if (s[i] == s[i - 1]) {
      rc = hfc_error_set(HFC_EFORMAT, "%s: camera_id %u appears twice", label, s[i]);
      break;
    }
  free(s);
  return rc;
}

int hfc_sh_lighting_parse(const void *data, size_t n, const char *label, hfc_sh_lighting **out) {
  *out = NULL;
  const char *buf = data, *end = buf + n;
  size_t ml = strlen(HFC_SH_MAGIC);
  const char *nl = memchr(buf, '\n', n);
  size_t l0 = nl ? (size_t)(nl - buf) : n;
  while (l0 > 0 && buf[l0 - 1] == '\r') l0--;
  HFC_RETURN_ERROR_IF(l0 != ml || memcmp(buf, HFC_SH_MAGIC, ml) != 0, HFC_EFORMAT,
                      "%s: not a lighting file (first line must be \"%s\")", label, HFC_SH_MAGIC);
  /* count data lines first so that one allocation holds them */
  size_t n_rows = 0;
  for (const char *p = buf; p < end;) {
    const char *e = memchr(p, '\n', (size_t)(end - p));
    if (!e) e = end;
    const char *q = p;
    while (q < e && is_space(*q)) q++;
    if (q < e && *q != '#') n_rows++;
    p = e + 1;
  }
  HFC_RETURN_ERROR_IF(n_rows == 0, HFC_EFORMAT, "%s: no camera in the lighting file", label);
  hfc_sh_lighting *l = NULL;
  int rc = hfc_sh_lighting_create(n_rows, &l);
  if (rc < 0) return hfc__enomem_name_file(rc, label);
  size_t row = 0, line_no = 0;
  for (const char *p = buf; p < end;) {
    const char *e = memchr(p, '\n', (size_t)(end - p));
    if (!e) e = end;
    line_no++;
    const char *q = p;
    while (q < e && is_space(*q)) q++;
    if (q < e && *q != '#') {
      double vals[HFC_SH_N_COEFFS];
      int count = 0;
      while (q < e) {
        const char *s = q;
        while (q < e && !is_space(*q)) q++;
        if (count == 0) {
          int64_t id;
          char show[48];
          if (hfc__parse_int64(s, (size_t)(q - s), &id) < 0 || id < 0 || id > UINT32_MAX)
            HFC_FAIL_GOTO(rc, fail, HFC_EFORMAT, "%s:%zu: bad camera_id '%s'", label, line_no,
                          hfc__show_token(s, (size_t)(q - s), show));
          l->camera_ids[row] = (uint32_t)id;
        } else if (count <= HFC_SH_N_COEFFS) {
          double v;
          char show[48];
          if (hfc__parse_double(s, (size_t)(q - s), &v) < 0)
            HFC_FAIL_GOTO(rc, fail, HFC_EFORMAT, "%s:%zu: not a number: '%s'", label, line_no,
                          hfc__show_token(s, (size_t)(q - s), show));
          if (!isfinite(v))
            HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "%s:%zu: coefficient %d is not finite", label,
                          line_no, count - 1);
          vals[count - 1] = v;
        }
        count++;
        while (q < e && is_space(*q)) q++;
      }
      if (count != HFC_SH_N_COEFFS + 1)
        HFC_FAIL_GOTO(rc, fail, HFC_EFORMAT,
                      "%s:%zu: expected 28 numbers (camera_id and 27 coefficients), got %d", label,
                      line_no, count);
      memcpy(l->coeffs + HFC_SH_N_COEFFS * row, vals, sizeof vals);
      row++;
    }
    p = e + 1;
  }
  HFC_CHECK_GOTO(rc, check_unique(l->camera_ids, l->n_cameras, label), fail);
  *out = l;
  return 0;
fail:
  hfc_sh_lighting_free(l);
  return rc;
}

int hfc_sh_lighting_read(const char *path, hfc_sh_lighting **out) {
  *out = NULL;
  uint8_t *buf;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, HFC_SH_MAX_FILE, &buf, &n));
  int rc = hfc_sh_lighting_parse(buf, n, path, out);
  free(buf);
  return rc;
}

int hfc_sh_lighting_serialize(const hfc_sh_lighting *l, char **out, size_t *out_n) {
  *out = NULL;
  *out_n = 0;
  HFC_RETURN_ERROR_IF(l->n_cameras == 0, HFC_EINVAL, "lighting: no camera to write");
  for (size_t i = 0; i < HFC_SH_N_COEFFS * l->n_cameras; i++)
    HFC_RETURN_ERROR_IF(!isfinite(l->coeffs[i]), HFC_ERANGE,
                        "lighting: camera %u coefficient %zu is not finite",
                        l->camera_ids[i / HFC_SH_N_COEFFS], i % HFC_SH_N_COEFFS);
  HFC_FORWARD_IF_ERROR(check_unique(l->camera_ids, l->n_cameras, "lighting"));
  char *buf = NULL;
  size_t cap = 0;
  FILE *f = open_memstream(&buf, &cap);
  if (!f) return hfc_error_set(HFC_ENOMEM, "lighting: out of memory");
  hfc__c_locale loc;
  int have_loc = hfc__c_locale_begin(&loc) == 0;
  fprintf(f,
          "%s\n"
          "# shade(n) = c0 + c1*y + c2*z + c3*x + c4*x*y + c5*y*z + c6*(3*z^2-1) + c7*x*z + "
          "c8*(x^2-y^2)\n"
          "# n: unit world-space normal; colour = albedo * shade per channel (RGB, values 0..1)\n"
          "# CAMERA_ID R0..R8 G0..G8 B0..B8\n"
          "# Number of cameras: %zu\n",
          HFC_SH_MAGIC, l->n_cameras);
  for (size_t i = 0; i < l->n_cameras; i++) {
    fprintf(f, "%u", l->camera_ids[i]);
    for (int k = 0; k < HFC_SH_N_COEFFS; k++)
      fprintf(f, " %.17g", l->coeffs[HFC_SH_N_COEFFS * i + (size_t)k]);
    fputc('\n', f);
  }
  if (have_loc) hfc__c_locale_end(&loc);
  int bad = ferror(f);
  fclose(f);
  if (bad || !have_loc) {
    free(buf);
    return hfc_error_set(bad ? HFC_ENOMEM : HFC_EINTERNAL,
                         "lighting: cannot format the file (%s)", bad ? "out of memory" : "locale");
  }
  *out = buf;
  *out_n = cap;
  return 0;
}

int hfc_sh_lighting_write(const char *path, const hfc_sh_lighting *l) {
  char *buf;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_sh_lighting_serialize(l, &buf, &n));
  int rc = hfc_atomic_write_buffer(path, buf, n);
  free(buf);
  return rc;
}
