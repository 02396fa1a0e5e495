/* PNG reading through libpng's sequential API (read_info, read_image, read_end), decoding straight
 * into the rows of the hfc_image (no intermediate copy). libpng reports errors by longjmp; all
 * state touched after setjmp lives in `struct ctx` (reached through a pointer, so it survives the
 * jump without volatile qualifiers). */
#include "io/hfc_png.h"

#include <errno.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

struct ctx {
  const char *path;
  FILE *fp;
  const uint8_t *mem; /* in-memory source when fp is NULL */
  size_t mem_n, mem_pos;
  png_structp png;
  png_infop info;
  hfc_image *img;
  png_bytep *rows;
  char reason[160];
  int rc; /* a status recorded outside libpng (size limit, allocation) */
};

static void on_error(png_structp png, png_const_charp msg) {
  struct ctx *c = png_get_error_ptr(png);
  snprintf(c->reason, sizeof c->reason, "%s", msg ? msg : "libpng error");
  png_longjmp(png, 1);
}

/* Ancillary-chunk quirks (bad iCCP profiles, CRC errors in text chunks) are harmless. */
static void on_warning(png_structp png, png_const_charp msg) { (void)png, (void)msg; }

static void on_read(png_structp png, png_bytep data, size_t n) {
  struct ctx *c = png_get_io_ptr(png);
  if (!c->fp) {
    if (n > c->mem_n - c->mem_pos) png_error(png, "unexpected end of data");
    memcpy(data, c->mem + c->mem_pos, n);
    c->mem_pos += n;
    return;
  }
  if (fread(data, 1, n, c->fp) != n)
    png_error(png, ferror(c->fp) ? "read error" : "unexpected end of file");
}

/* Everything that may longjmp. Returns 0, or -1 after a libpng error (reason set) or a
 * negative status in c->rc. */
static int decode(struct ctx *c) {
  if (setjmp(png_jmpbuf(c->png))) return -1;
  png_set_read_fn(c->png, c, on_read);
  png_read_info(c->png, c->info);
  png_uint_32 w, h;
  int depth, color, interlace;
  png_get_IHDR(c->png, c->info, &w, &h, &depth, &color, &interlace, NULL, NULL);
  if (w > HFC_IMAGE_MAX_DIM || h > HFC_IMAGE_MAX_DIM) {
    c->rc = hfc_error_set(HFC_ERANGE, "%s: image size %ux%u exceeds the limit of %d", c->path,
                          (unsigned)w, (unsigned)h, HFC_IMAGE_MAX_DIM);
    return -1;
  }
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(c->png);
  if ((color & PNG_COLOR_MASK_COLOR) == 0 && depth < 8) png_set_expand_gray_1_2_4_to_8(c->png);
  if (png_get_valid(c->png, c->info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(c->png);
  if (depth == 16) png_set_swap(c->png); /* PNG is big-endian; hfc_image is native (x86, ARM) */
  png_set_interlace_handling(c->png);
  png_read_update_info(c->png, c->info);
  int channels = png_get_channels(c->png, c->info);
  int out_depth = png_get_bit_depth(c->png, c->info);
  c->rc = hfc_image_create((int32_t)w, (int32_t)h, channels,
                           out_depth == 16 ? HFC_PIXEL_U16 : HFC_PIXEL_U8, &c->img);
  if (c->rc < 0) return -1;
  HFC_NEW_ARRAY(c->rows, h);
  if (!c->rows) {
    c->rc = HFC_ENOMEM;
    return -1;
  }
  for (png_uint_32 y = 0; y < h; y++) c->rows[y] = hfc_image_row(c->img, (int32_t)y);
  png_read_image(c->png, c->rows);
  png_read_end(c->png, NULL); /* checks the trailing chunks' CRCs and IEND */
  return 0;
}

int hfc__png_read(const char *path, hfc_image **out) {
  *out = NULL;
  struct ctx c;
  memset(&c, 0, sizeof c);
  c.path = path;
  int rc = HFC_OK;
  c.fp = fopen(path, "rb");
  if (!c.fp) {
    int e = errno;
    if (e == ENOENT) return hfc_error_set(HFC_ENOENT, "%s: no such file", path);
    return hfc_error_set(HFC_EIO, "%s: cannot open: %s", path, strerror(e));
  }
  c.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &c, on_error, on_warning);
  if (c.png) c.info = png_create_info_struct(c.png);
  if (!c.png || !c.info) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
  if (decode(&c) < 0) {
    if (c.rc < 0)
      rc = c.rc;
    else
      rc = hfc_error_set(HFC_EFORMAT, "%s: truncated or corrupt PNG file (%s)", path, c.reason);
    goto out;
  }
  *out = c.img;
  c.img = NULL;
out:
  if (c.png) png_destroy_read_struct(&c.png, c.info ? &c.info : NULL, NULL);
  fclose(c.fp);
  free(c.rows);
  hfc_image_free(c.img);
  return rc;
}

int hfc__png_read_mem(const char *label, const void *data, size_t n, hfc_image **out) {
  *out = NULL;
  struct ctx c;
  memset(&c, 0, sizeof c);
  c.path = label;
  c.mem = data;
  c.mem_n = n;
  int rc = HFC_OK;
  c.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &c, on_error, on_warning);
  if (c.png) c.info = png_create_info_struct(c.png);
  if (!c.png || !c.info) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  if (decode(&c) < 0) {
    if (c.rc < 0)
      rc = c.rc;
    else
      rc = hfc_error_set(HFC_EFORMAT, "%s: truncated or corrupt PNG image (%s)", label, c.reason);
    goto out;
  }
  *out = c.img;
  c.img = NULL;
out:
  if (c.png) png_destroy_read_struct(&c.png, c.info ? &c.info : NULL, NULL);
  free(c.rows);
  hfc_image_free(c.img);
  return rc;
}

/* ---- encoding into memory ---- */

struct wctx {
  uint8_t *buf;
  size_t n, cap;
  int oom;
  char reason[160];
};

static void on_write(png_structp png, png_bytep data, size_t n) {
  struct wctx *w = png_get_io_ptr(png);
  if (n > w->cap - w->n) {
    size_t cap = w->cap ? w->cap : 4096;
    while (n > cap - w->n) cap *= 2;
    uint8_t *b = hfc_realloc_array(w->buf, cap, 1);
    if (!b) {
      w->oom = 1;
      png_error(png, "out of memory");
    }
    w->buf = b;
    w->cap = cap;
  }
  memcpy(w->buf + w->n, data, n);
  w->n += n;
}

static void on_flush(png_structp png) { (void)png; }

static void on_werror(png_structp png, png_const_charp msg) {
  struct wctx *w = png_get_error_ptr(png);
  snprintf(w->reason, sizeof w->reason, "%s", msg ? msg : "libpng error");
  png_longjmp(png, 1);
}

static int encode(png_structp png, png_infop info, const hfc_image *img, png_bytep *rows) {
  if (setjmp(png_jmpbuf(png))) return -1;
  static const int color[5] = {0, PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA,
                               PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGB_ALPHA};
  int depth = img->type == HFC_PIXEL_U16 ? 16 : 8;
  png_set_IHDR(png, info, (png_uint_32)img->width, (png_uint_32)img->height, depth,
               color[img->channels], PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_write_info(png, info);
  if (depth == 16) png_set_swap(png);
  png_write_image(png, rows);
  png_write_end(png, NULL);
  return 0;
}

int hfc__png_write_mem(const hfc_image *img, const char *label, uint8_t **buf, size_t *n) {
  *buf = NULL;
  *n = 0;
  HFC_RETURN_ERROR_IF(img->type != HFC_PIXEL_U8 && img->type != HFC_PIXEL_U16, HFC_EINVAL,
                      "%s: PNG holds only 8- and 16-bit samples", label);
  HFC_RETURN_ERROR_IF(img->channels < 1 || img->channels > 4 || img->width <= 0 || img->height <= 0,
                      HFC_ERANGE, "%s: cannot encode a %dx%d image with %d channels as PNG", label,
                      img->width, img->height, img->channels);
  struct wctx w;
  memset(&w, 0, sizeof w);
  int rc = HFC_OK;
  png_bytep *rows = NULL;
  png_infop info = NULL;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &w, on_werror, on_warning);
  if (png) info = png_create_info_struct(png);
  HFC_NEW_ARRAY(rows, (size_t)img->height);
  if (!png || !info || !rows) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
  for (int32_t y = 0; y < img->height; y++) rows[y] = hfc_image_row(img, y);
  png_set_write_fn(png, &w, on_write, on_flush);
  if (encode(png, info, img, rows) < 0) {
    if (w.oom) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", label);
    HFC_FAIL_GOTO(rc, out, HFC_EINTERNAL, "%s: PNG encoding failed (%s)", label, w.reason);
  }
  *buf = w.buf;
  *n = w.n;
  w.buf = NULL;
out:
  if (png) png_destroy_write_struct(&png, info ? &info : NULL);
  free(rows);
  free(w.buf);
  return rc;
}
