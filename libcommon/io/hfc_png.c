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
