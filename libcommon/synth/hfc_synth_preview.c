/* Contact sheet of one frame of any studio: every images/camXX/ folder, in camera order. */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "io/hfc_image_io.h"
#include "synth/hfc_synth.h"

#define GAP 4
#define MAX_CAMS 1000

static int cmp_int(const void *a, const void *b) {
  int x = *(const int *)a, y = *(const int *)b;
  return (x > y) - (x < y);
}

/* Camera indices of the images/camXX folders, sorted. */
static int list_cameras(const char *images, int *ids, int *n) {
  DIR *d = opendir(images);
  *n = 0;
  if (!d) return hfc_error_set(HFC_ENOENT, "%s: no such folder (not a studio?)", images);
  struct dirent *e;
  while ((e = readdir(d)) != NULL && *n < MAX_CAMS) {
    int k, len = 0;
    if (sscanf(e->d_name, "cam%d%n", &k, &len) == 1 && e->d_name[len] == '\0' && k >= 0 &&
        strlen(e->d_name) >= 5)
      ids[(*n)++] = k;
  }
  closedir(d);
  HFC_RETURN_ERROR_IF(*n == 0, HFC_ENOENT, "%s: no camXX folders", images);
  qsort(ids, (size_t)*n, sizeof *ids, cmp_int);
  return HFC_OK;
}

static int find_frame(const char *images, int cam, int frame, char *path, size_t cap) {
  static const char *EXTS[] = {".png", ".jpg", ".jpeg", ".exr", ".tif", ".tiff"};
  for (size_t i = 0; i < sizeof EXTS / sizeof *EXTS; i++) {
    int n = snprintf(path, cap, "%s/cam%02d/%06d%s", images, cam, frame, EXTS[i]);
    HFC_RETURN_ERROR_IF(n < 0 || (size_t)n >= cap, HFC_ERANGE, "%s: path too long", images);
    if (hfc_path_exists(path)) return HFC_OK;
  }
  return hfc_error_set(HFC_ENOENT, "%s/cam%02d/%06d.png: no such file", images, cam, frame);
}

/* Box-filter shrink (or nearest enlarge) of src into the tile at (x0, y0) of sheet. */
static void place(const hfc_image *src, hfc_image *sheet, int x0, int y0, int tw, int th) {
  double sx = (double)src->width / tw, sy = (double)src->height / th;
  for (int y = 0; y < th; y++)
    for (int x = 0; x < tw; x++) {
      int xa = (int)floor(x * sx), xb = (int)ceil((x + 1) * sx);
      int ya = (int)floor(y * sy), yb = (int)ceil((y + 1) * sy);
      if (xb <= xa) xb = xa + 1;
      if (yb <= ya) yb = ya + 1;
      if (xb > src->width) xb = src->width;
      if (yb > src->height) yb = src->height;
      double acc[3] = {0, 0, 0};
      int cnt = 0;
      for (int yy = ya; yy < yb; yy++) {
        const float *row = hfc_image_row(src, yy);
        for (int xx = xa; xx < xb; xx++, cnt++)
          for (int c = 0; c < 3; c++) acc[c] += row[3 * xx + c];
      }
      float *out = (float *)hfc_image_row(sheet, y0 + y) + 3 * (x0 + x);
      for (int c = 0; c < 3; c++) {
        double v = cnt ? acc[c] / cnt : 0;
        out[c] = (float)(v < 0 ? 0 : (v > 1 ? 1 : v));
      }
    }
}

int hfc_synth_preview(const char *studio, int frame, int tile, const char *sheet_path) {
  HFC_RETURN_ERROR_IF(frame < 0, HFC_EINVAL, "--preview-frame: %d is negative", frame);
  HFC_RETURN_ERROR_IF(tile < 16 || tile > 4096, HFC_EINVAL, "--preview-tile: %d is not in 16..4096",
                      tile);
  int rc = HFC_OK, n = 0, *ids = NULL;
  char images[4096], path[4200];
  hfc_image **imgs = NULL, *sheet = NULL, *u8 = NULL;
  HFC_CHECK_GOTO(rc, hfc_path_join(images, sizeof images, studio, "images"), out);
  HFC_NEW_ARRAY(ids, MAX_CAMS);
  if (!ids) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "preview: out of memory");
  HFC_CHECK_GOTO(rc, list_cameras(images, ids, &n), out);
  HFC_NEW_ZEROED(imgs, (size_t)n);
  if (!imgs) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "preview: out of memory");
  int th = 0;
  for (int i = 0; i < n; i++) {
    HFC_CHECK_GOTO(rc, find_frame(images, ids[i], frame, path, sizeof path), out);
    HFC_CHECK_GOTO(rc, hfc_image_read_as(path, HFC_PIXEL_F32, 3, &imgs[i]), out);
    int h = (int)lround((double)tile * imgs[i]->height / imgs[i]->width);
    if (h < 1) h = 1;
    if (h > th) th = h;
  }
  int cols = (int)ceil(sqrt((double)n)), rows = (n + cols - 1) / cols;
  HFC_CHECK_GOTO(rc, hfc_image_create(cols * (tile + GAP) + GAP, rows * (th + GAP) + GAP, 3,
                                      HFC_PIXEL_F32, &sheet),
                 out);
  for (int y = 0; y < sheet->height; y++) {
    float *row = hfc_image_row(sheet, y);
    for (int x = 0; x < 3 * sheet->width; x++) row[x] = 0.5f;
  }
  for (int i = 0; i < n; i++) {
    int h = (int)lround((double)tile * imgs[i]->height / imgs[i]->width);
    if (h < 1) h = 1;
    place(imgs[i], sheet, GAP + (i % cols) * (tile + GAP), GAP + (i / cols) * (th + GAP), tile, h);
  }
  HFC_CHECK_GOTO(rc, hfc_image_convert(sheet, HFC_PIXEL_U8, &u8), out);
  HFC_CHECK_GOTO(rc, hfc_image_write(sheet_path, u8, NULL), out);
out:
  if (imgs)
    for (int i = 0; i < n; i++) hfc_image_free(imgs[i]);
  free(imgs);
  free(ids);
  hfc_image_free(sheet);
  hfc_image_free(u8);
  return rc;
}
