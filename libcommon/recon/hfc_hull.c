/* Visual-hull point test over the masks of one frame. */
#include "recon/hfc_hull.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

struct hfc_hull {
  const hfc_studio *s; /* borrowed */
  int min_views;
  hfc_image **mask;    /* owned, [n_cameras] */
  hfc_image **dilated; /* owned, [n_cameras]; equal to mask[i] (not separately owned) when margin 0 */
  size_t *n_fg;        /* owned, [n_cameras] */
  int margin;
};

/* Square dilation by r pixels, separable: rows then columns. */
static int dilate(const hfc_image *m, int r, hfc_image **out) {
  hfc_image *a = NULL, *b = NULL;
  int rc = 0;
  HFC_CHECK_GOTO(rc, hfc_image_create(m->width, m->height, 1, HFC_PIXEL_U8, &a), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(m->width, m->height, 1, HFC_PIXEL_U8, &b), out);
  for (int y = 0; y < m->height; y++) {
    const uint8_t *src = hfc_image_row(m, y);
    uint8_t *dst = hfc_image_row(a, y);
    int last = -1000000; /* last foreground x seen scanning right, then left */
    for (int x = 0; x < m->width; x++) {
      if (src[x]) last = x;
      dst[x] = (x - last <= r) ? 255 : 0;
    }
    last = 1000000;
    for (int x = m->width - 1; x >= 0; x--) {
      if (src[x]) last = x;
      if (last - x <= r) dst[x] = 255;
    }
  }
  for (int x = 0; x < m->width; x++) {
    int last = -1000000;
    for (int y = 0; y < m->height; y++) {
      if (((const uint8_t *)hfc_image_row(a, y))[x]) last = y;
      ((uint8_t *)hfc_image_row(b, y))[x] = (y - last <= r) ? 255 : 0;
    }
    last = 1000000;
    for (int y = m->height - 1; y >= 0; y--) {
      if (((const uint8_t *)hfc_image_row(a, y))[x]) last = y;
      if (last - y <= r) ((uint8_t *)hfc_image_row(b, y))[x] = 255;
    }
  }
  *out = b;
  b = NULL;
out:
  hfc_image_free(a);
  hfc_image_free(b);
  return rc;
}

int hfc_hull_create(const hfc_studio *s, const char *masks_subdir, int64_t frame, int margin_px,
                    int min_views, hfc_hull **out) {
  *out = NULL;
  hfc_hull *h = NULL;
  int rc = 0;
  HFC_RETURN_ERROR_IF(margin_px < 0 || margin_px > 10000, HFC_EINVAL, "hull margin %d px out of range",
                      margin_px);
  HFC_NEW_ZEROED(h, 1);
  if (!h) return hfc_error_set(HFC_ENOMEM, "out of memory");
  h->s = s;
  h->min_views = min_views < 1 ? 1 : min_views;
  h->margin = margin_px;
  HFC_NEW_ZEROED(h->mask, s->n_cameras);
  HFC_NEW_ZEROED(h->dilated, s->n_cameras);
  HFC_NEW_ZEROED(h->n_fg, s->n_cameras);
  if (!h->mask || !h->dilated || !h->n_fg) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t c = 0; c < s->n_cameras; c++) {
    HFC_CHECK_GOTO(rc, hfc_studio_read_mask(s, masks_subdir, c, frame, &h->mask[c]), out);
    const hfc_image *m = h->mask[c];
    for (int y = 0; y < m->height; y++) {
      const uint8_t *row = hfc_image_row(m, y);
      for (int x = 0; x < m->width; x++) h->n_fg[c] += row[x] != 0;
    }
    if (margin_px > 0)
      HFC_CHECK_GOTO(rc, dilate(m, margin_px, &h->dilated[c]), out);
    else
      h->dilated[c] = h->mask[c];
  }
  *out = h;
  h = NULL;
out:
  hfc_hull_free(h);
  return rc;
}

void hfc_hull_free(hfc_hull *h) {
  if (!h) return;
  for (size_t c = 0; c < h->s->n_cameras; c++) {
    if (h->dilated && h->mask && h->dilated[c] != h->mask[c]) hfc_image_free(h->dilated[c]);
    if (h->mask) hfc_image_free(h->mask[c]);
  }
  free(h->mask);
  free(h->dilated);
  free(h->n_fg);
  free(h);
}

/* Pixel of X in camera c, or 0 when X is behind it or outside its image. */
static int pixel_of(const hfc_hull *h, size_t c, const double X[3], int *px, int *py) {
  double uv[2];
  if (hfc_studio_project(h->s, c, X, uv) != 0 || !isfinite(uv[0]) || !isfinite(uv[1])) return 0;
  const hfc_studio_camera *cam = &h->s->cameras[c];
  if (uv[0] < 0 || uv[1] < 0 || uv[0] >= cam->width || uv[1] >= cam->height) return 0;
  *px = (int)uv[0]; /* COLMAP convention: pixel i covers [i, i+1) */
  *py = (int)uv[1];
  return 1;
}

int hfc_hull_contains(const hfc_hull *h, const double X[3]) {
  int views = 0;
  for (size_t c = 0; c < h->s->n_cameras; c++) {
    int x, y;
    if (!pixel_of(h, c, X, &x, &y)) continue;
    if (!((const uint8_t *)hfc_image_row(h->dilated[c], y))[x]) return 0;
    views++;
  }
  return views >= h->min_views;
}

int hfc_hull_n_views(const hfc_hull *h, const double X[3]) {
  int views = 0;
  for (size_t c = 0; c < h->s->n_cameras; c++) {
    int x, y;
    views += pixel_of(h, c, X, &x, &y);
  }
  return views;
}

const hfc_image *hfc_hull_mask(const hfc_hull *h, size_t cam) { return h->mask[cam]; }
const hfc_image *hfc_hull_mask_dilated(const hfc_hull *h, size_t cam) { return h->dilated[cam]; }
int hfc_hull_min_views(const hfc_hull *h) { return h->min_views; }
size_t hfc_hull_n_foreground(const hfc_hull *h, size_t cam) { return h->n_fg[cam]; }
const hfc_studio *hfc_hull_studio(const hfc_hull *h) { return h->s; }
