/* Spherical-harmonics irradiance shading (bands 0-2) and the per-camera lighting file.
 *
 * Shading (METHOD.md section 4), with n = (x, y, z) a UNIT normal in WORLD coordinates:
 *   shade_c(n) = c0 + c1 y + c2 z + c3 x + c4 xy + c5 yz + c6 (3z^2 - 1) + c7 xz + c8 (x^2 - y^2)
 *   colour_c   = albedo_c * shade_c(n)                                        c = R, G, B
 * The normalisation constants of the real SH basis are folded into the coefficients. World space
 * is used because the studio's lighting is fixed while the actor moves; one coefficient set per
 * camera absorbs that camera's colour response.
 *
 * Coefficient layout: double[27] = [channel][9], i.e. coeffs[9 * c + k] is c_k of channel c
 * (R = 0, G = 1, B = 2). Basis order k = 0..8 as in the formula above.
 *
 * Lighting file (text, C locale, %.17g, '#' header; docs/render.md):
 *   # hifecap SH lighting v1
 *   # shade(n) = c0 + c1*y + c2*z + c3*x + c4*x*y + c5*y*z + c6*(3*z^2-1) + c7*x*z + c8*(x^2-y^2)
 *   # n: unit world-space normal; colour = albedo * shade per channel (RGB, values 0..1)
 *   # CAMERA_ID R0..R8 G0..G8 B0..B8
 *   # Number of cameras: 2
 *   1 0.8 0 0.1 ...                        (camera_id, then 27 numbers)
 * The first line must be exactly the magic line. Other lines starting with '#' and blank lines
 * are ignored. camera_id is COLMAP's camera_id (uint32), unique within the file; every number
 * must be finite. */
#ifndef HFC_SH_H
#define HFC_SH_H

#include <stddef.h>
#include <stdint.h>

#define HFC_SH_N_BASIS 9
#define HFC_SH_N_COEFFS 27
#define HFC_SH_MAGIC "# hifecap SH lighting v1"
/* Largest lighting file read (bytes). */
#define HFC_SH_MAX_FILE ((size_t)1 << 26)

/* The 9 basis values of a unit normal: the linear design row of a least-squares fit
 * (colour_c = sum_k (albedo_c * y[k]) * coeffs[9 c + k]). dy_dn, when not NULL, receives the
 * 9x3 row-major Jacobian dy[k]/dn[j] treating n as free (no normalisation). */
void hfc_sh_basis(const double n[3], double y[9], double dy_dn[27]);

/* Shade of one normal for the three channels. n need not be unit: it is normalised first.
 * Returns 0, or 1 (no message) when n is zero or not finite: shade is then NaN. */
int hfc_sh_shade(const double coeffs[27], const double n[3], double shade[3]);

/* colour = albedo * shade(normalise(n_raw)), per channel, with Jacobians (row-major, each may be
 * NULL):
 *   J_coeffs  3x27  dcolour_c / dcoeffs[j] (zero outside channel c's block of 9)
 *   J_normal  3x3   dcolour_c / dn_raw[j], through the normalisation
 *   J_albedo  3x3   dcolour_c / dalbedo[j] (diagonal: shade_c)
 * Returns 0, or 1 (no message) for a zero or non-finite n (colour NaN, Jacobians untouched). */
int hfc_sh_color(const double coeffs[27], const double n_raw[3], const double albedo[3],
                 double color[3], double J_coeffs[81], double J_normal[9], double J_albedo[9]);

/* Per-camera lighting: plain data, owned by whoever created it (hfc_sh_lighting_free). */
typedef struct hfc_sh_lighting {
  size_t n_cameras;
  uint32_t *camera_ids; /* [n_cameras], unique */
  double *coeffs;       /* [27 n_cameras]: camera i's block at coeffs + 27 i */
} hfc_sh_lighting;

/* n_cameras zeroed entries (ids 0: the caller sets them). Caller frees with
 * hfc_sh_lighting_free. */
int hfc_sh_lighting_create(size_t n_cameras, hfc_sh_lighting **out);
void hfc_sh_lighting_free(hfc_sh_lighting *l);
/* Index of camera_id, or -1. */
long hfc_sh_lighting_find(const hfc_sh_lighting *l, uint32_t camera_id);
/* Coefficients of camera_id (borrowed, 27 doubles), or NULL. */
const double *hfc_sh_lighting_get(const hfc_sh_lighting *l, uint32_t camera_id);

/* Parses a lighting file's bytes (need not be NUL-terminated); label names it in messages,
 * "gt/lighting.txt:4: expected 28 numbers (camera_id and 27 coefficients), got 12".
 * Rejects: a missing magic line, junk or non-finite numbers, a wrong count on a line, a
 * camera_id outside uint32, duplicate camera_ids, a file with no camera. *out: caller frees. */
int hfc_sh_lighting_parse(const void *buf, size_t n, const char *label, hfc_sh_lighting **out);
int hfc_sh_lighting_read(const char *path, hfc_sh_lighting **out);
/* Text of the file (caller frees with free()); *n excludes the terminating NUL. Rows in the
 * struct's order. Checks ids unique and numbers finite first. */
int hfc_sh_lighting_serialize(const hfc_sh_lighting *l, char **buf, size_t *n);
/* Writes atomically (core/hfc_atomic.h). */
int hfc_sh_lighting_write(const char *path, const hfc_sh_lighting *l);

#endif
