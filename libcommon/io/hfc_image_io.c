/* Image files: the C side of the OpenImageIO shim.
 *
 * Reading: check that the file exists and that its first bytes are the magic of the format its
 * extension names (so that "not a PNG file" is precise instead of whatever the decoder says),
 * then let OIIO decode straight into the hfc_image buffer. Writing: pick the sample type and
 * channels the format can hold, then let OIIO write the atomic temp file. */
#include "io/hfc_image_io.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "io/hfc_png.h"
#include "shim/hfc_oiio_shim.h"

typedef enum file_kind { KIND_OTHER, KIND_PNG, KIND_JPEG, KIND_EXR, KIND_TIFF } file_kind;

static file_kind kind_of(const char *path) {
  const char *slash = strrchr(path, '/');
  const char *base = slash ? slash + 1 : path;
  const char *dot = strrchr(base, '.');
  if (!dot) return KIND_OTHER;
  dot++;
  if (!strcasecmp(dot, "png")) return KIND_PNG;
  if (!strcasecmp(dot, "jpg") || !strcasecmp(dot, "jpeg")) return KIND_JPEG;
  if (!strcasecmp(dot, "exr")) return KIND_EXR;
  if (!strcasecmp(dot, "tif") || !strcasecmp(dot, "tiff")) return KIND_TIFF;
  return KIND_OTHER;
}

static const char *kind_name(file_kind k) {
  switch (k) {
    case KIND_PNG:
      return "PNG";
    case KIND_JPEG:
      return "JPEG";
    case KIND_EXR:
      return "EXR";
    case KIND_TIFF:
      return "TIFF";
    case KIND_OTHER:
      break;
  }
  return "image";
}

static int magic_ok(file_kind k, const uint8_t *b, size_t n) {
  static const uint8_t png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static const uint8_t exr[4] = {0x76, 0x2f, 0x31, 0x01};
  switch (k) {
    case KIND_PNG:
      return n >= 8 && !memcmp(b, png, 8);
    case KIND_JPEG:
      return n >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff;
    case KIND_EXR:
      return n >= 4 && !memcmp(b, exr, 4);
    case KIND_TIFF: /* classic TIFF (42) and BigTIFF (43), either byte order */
      return n >= 4 && ((b[0] == 'I' && b[1] == 'I' && (b[2] == 42 || b[2] == 43) && b[3] == 0) ||
                        (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && (b[3] == 42 || b[3] == 43)));
    case KIND_OTHER:
      return 1;
  }
  return 1;
}

/* Existence, readability, emptiness and magic, each with its own message. Sets *is_png when
 * the content is PNG (whatever the extension), which we decode without OIIO (io/hfc_png.h). */
static int precheck(const char *path, file_kind k, int *is_png) {
  *is_png = 0;
  FILE *f = fopen(path, "rb");
  if (!f) {
    int e = errno;
    if (e == ENOENT || e == ENOTDIR) return hfc_error_set(HFC_ENOENT, "%s: no such file", path);
    return hfc_error_set(HFC_EIO, "%s: cannot open: %s", path, strerror(e));
  }
  struct stat st;
  if (fstat(fileno(f), &st) == 0 && S_ISDIR(st.st_mode)) {
    fclose(f);
    return hfc_error_set(HFC_EIO, "%s: is a folder, not an image file", path);
  }
  uint8_t head[8];
  size_t n = fread(head, 1, sizeof head, f);
  int rerr = ferror(f);
  fclose(f);
  HFC_RETURN_ERROR_IF(rerr, HFC_EIO, "%s: cannot read", path);
  HFC_RETURN_ERROR_IF(n == 0, HFC_EFORMAT, "%s: empty file", path);
  HFC_RETURN_ERROR_IF(!magic_ok(k, head, n), HFC_EFORMAT, "%s: not a%s %s file", path,
                      k == KIND_EXR ? "n" : "", kind_name(k));
  *is_png = magic_ok(KIND_PNG, head, n);
  return HFC_OK;
}

hfc_image_write_opts hfc_image_write_opts_default(void) {
  hfc_image_write_opts o = {0, -1, 0};
  return o;
}

/* Reads the file's first min(channels, 4) channels in the file's own type. */
static int read_file(const char *path, hfc_image **out) {
  *out = NULL;
  int is_png;
  HFC_FORWARD_IF_ERROR(precheck(path, kind_of(path), &is_png));
  if (is_png) return hfc__png_read(path, out);
  hfc_oiio_input *in = NULL;
  hfc_oiio_spec spec;
  hfc_image *img = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_oiio_input_open(path, path, &in, &spec), out);
  int channels = spec.channels < 4 ? spec.channels : 4;
  hfc_pixel_type t = spec.type;
  HFC_CHECK_GOTO(rc, hfc_image_create(spec.width, spec.height, channels, t, &img), out);
  HFC_CHECK_GOTO(rc, hfc_oiio_input_read(in, channels, t, img->data, img->stride), out);
  *out = img;
  img = NULL;
out:
  hfc_oiio_input_close(in);
  hfc_image_free(img);
  return rc;
}

int hfc_image_read(const char *path, hfc_image **out) { return read_file(path, out); }

int hfc_image_decode_mem(const char *label, const void *data, size_t n, hfc_image **out) {
  *out = NULL;
  const uint8_t *b = data;
  HFC_RETURN_ERROR_IF(n == 0, HFC_EFORMAT, "%s: empty image", label);
  if (magic_ok(KIND_PNG, b, n)) return hfc__png_read_mem(label, data, n, out);
  const char *name = magic_ok(KIND_JPEG, b, n)   ? "mem.jpg"
                     : magic_ok(KIND_TIFF, b, n) ? "mem.tif"
                     : magic_ok(KIND_EXR, b, n)  ? "mem.exr"
                                                 : NULL;
  HFC_RETURN_ERROR_IF(!name, HFC_EFORMAT, "%s: not a PNG, JPEG, TIFF or EXR image", label);
  hfc_oiio_input *in = NULL;
  hfc_oiio_spec spec;
  hfc_image *img = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_oiio_input_open_mem(data, n, name, label, &in, &spec), out);
  int channels = spec.channels < 4 ? spec.channels : 4;
  HFC_CHECK_GOTO(rc, hfc_image_create(spec.width, spec.height, channels, spec.type, &img), out);
  HFC_CHECK_GOTO(rc, hfc_oiio_input_read(in, channels, spec.type, img->data, img->stride), out);
  *out = img;
  img = NULL;
out:
  hfc_oiio_input_close(in);
  hfc_image_free(img);
  return rc;
}

int hfc_image_encode_png(const hfc_image *img, const char *label, uint8_t **buf, size_t *n) {
  *buf = NULL;
  *n = 0;
  if (img->type == HFC_PIXEL_U8 || img->type == HFC_PIXEL_U16)
    return hfc__png_write_mem(img, label, buf, n);
  hfc_image *tmp;
  HFC_FORWARD_IF_ERROR(hfc_image_convert(img, HFC_PIXEL_U16, &tmp));
  int rc = hfc__png_write_mem(tmp, label, buf, n);
  hfc_image_free(tmp);
  return rc;
}

int hfc_image_read_as(const char *path, hfc_pixel_type type, int channels, hfc_image **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(type != 0 && hfc_pixel_type_size(type) == 0, HFC_EINVAL,
                      "%s: invalid pixel type %d requested", path, (int)type);
  HFC_RETURN_ERROR_IF(channels < 0 || channels > 4, HFC_EINVAL,
                      "%s: %d channels requested (0 to 4)", path, channels);
  hfc_image *img = NULL, *tmp = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_image_read(path, &img), out);
  if (channels != 0 && channels != img->channels) {
    HFC_CHECK_GOTO(rc, hfc_image_convert_channels(img, channels, &tmp), out);
    hfc_image_free(img);
    img = tmp;
    tmp = NULL;
  }
  if (type != 0 && img->type != type) {
    HFC_CHECK_GOTO(rc, hfc_image_convert(img, type, &tmp), out);
    hfc_image_free(img);
    img = tmp;
    tmp = NULL;
  }
  *out = img;
  img = NULL;
out:
  hfc_image_free(img);
  hfc_image_free(tmp);
  return rc;
}

/* ---- channel conversion ---- */

static void copy_sample(void *drow, size_t di, const void *srow, size_t si, size_t ss) {
  memcpy((uint8_t *)drow + di * ss, (const uint8_t *)srow + si * ss, ss);
}

static void store_opaque(void *row, size_t i, hfc_pixel_type t) {
  switch (t) {
    case HFC_PIXEL_U8:
      ((uint8_t *)row)[i] = 255;
      break;
    case HFC_PIXEL_U16:
      ((uint16_t *)row)[i] = 65535;
      break;
    case HFC_PIXEL_F16:
      ((uint16_t *)row)[i] = 0x3c00;
      break; /* 1.0 */
    case HFC_PIXEL_F32:
      ((float *)row)[i] = 1.0f;
      break;
  }
}

/* Rec. 709 / sRGB luma weights (ITU-R BT.709-6, item 3.2), applied to the stored values. */
#define LUMA_R 0.2126f
#define LUMA_G 0.7152f
#define LUMA_B 0.0722f

static void luma_row_u8(uint8_t *d, int dc, const uint8_t *s, int sc, int32_t w) {
  /* Fixed point with weights summing to 2^16 exactly, so white stays 255. */
  const uint32_t wr = 13933, wg = 46871, wb = 4732;
  for (int32_t x = 0; x < w; x++, d += dc, s += sc)
    *d = (uint8_t)((wr * s[0] + wg * s[1] + wb * s[2] + 32768u) >> 16);
}

int hfc_image_convert_channels(const hfc_image *src, int channels, hfc_image **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(channels < 1 || channels > 4, HFC_EINVAL, "%d channels requested (1 to 4)",
                      channels);
  if (channels == src->channels) return hfc_image_clone(src, out);
  hfc_image *dst;
  HFC_FORWARD_IF_ERROR(hfc_image_create(src->width, src->height, channels, src->type, &dst));
  const int sc = src->channels, dc = channels;
  const hfc_pixel_type t = src->type;
  const size_t ss = hfc_pixel_type_size(t);
  const int src_alpha = (sc == 2 || sc == 4) ? sc - 1 : -1;
  const int dst_alpha = (dc == 2 || dc == 4) ? dc - 1 : -1;
  const int need_luma = sc >= 3 && dc <= 2;
  for (int32_t y = 0; y < src->height; y++) {
    const void *s = hfc_image_row(src, y);
    void *d = hfc_image_row(dst, y);
    if (need_luma && t == HFC_PIXEL_U8) {
      luma_row_u8(d, dc, s, sc, src->width);
    }
    for (int32_t x = 0; x < src->width; x++) {
      size_t si = (size_t)x * (size_t)sc, di = (size_t)x * (size_t)dc;
      if (need_luma) {
        if (t != HFC_PIXEL_U8) {
          float v = LUMA_R * hfc_image_sample_f32(s, si, t) +
                    LUMA_G * hfc_image_sample_f32(s, si + 1, t) +
                    LUMA_B * hfc_image_sample_f32(s, si + 2, t);
          hfc_image_store_f32(d, di, t, v);
        }
      } else if (dc <= 2) { /* gray from gray */
        copy_sample(d, di, s, si, ss);
      } else if (sc >= 3) { /* RGB from RGB */
        copy_sample(d, di, s, si, ss);
        copy_sample(d, di + 1, s, si + 1, ss);
        copy_sample(d, di + 2, s, si + 2, ss);
      } else { /* RGB from gray */
        copy_sample(d, di, s, si, ss);
        copy_sample(d, di + 1, s, si, ss);
        copy_sample(d, di + 2, s, si, ss);
      }
      if (dst_alpha >= 0) {
        if (src_alpha >= 0)
          copy_sample(d, di + (size_t)dst_alpha, s, si + (size_t)src_alpha, ss);
        else
          store_opaque(d, di + (size_t)dst_alpha, t);
      }
    }
  }
  *out = dst;
  return HFC_OK;
}

/* ---- writing ---- */

static int check_image(const char *path, const hfc_image *img) {
  HFC_RETURN_ERROR_IF(!img || !img->data, HFC_EINVAL, "%s: no image to write", path);
  size_t ss = hfc_pixel_type_size(img->type);
  HFC_RETURN_ERROR_IF(ss == 0, HFC_EINVAL, "%s: invalid pixel type %d", path, (int)img->type);
  HFC_RETURN_ERROR_IF(img->width <= 0 || img->height <= 0 || img->width > HFC_IMAGE_MAX_DIM ||
                          img->height > HFC_IMAGE_MAX_DIM,
                      HFC_ERANGE, "%s: image size %dx%d is out of range", path, (int)img->width,
                      (int)img->height);
  HFC_RETURN_ERROR_IF(img->channels < 1 || img->channels > 4, HFC_ERANGE,
                      "%s: %d channels (1 to 4 are supported)", path, (int)img->channels);
  HFC_RETURN_ERROR_IF(img->stride < (size_t)img->width * (size_t)img->channels * ss, HFC_EINVAL,
                      "%s: image stride %zu is shorter than a row", path, img->stride);
  return HFC_OK;
}

/* The sample type a format stores for an image of type t. */
static hfc_pixel_type stored_type(file_kind k, hfc_pixel_type t, int exr_half) {
  switch (k) {
    case KIND_JPEG:
      return HFC_PIXEL_U8;
    case KIND_PNG:
      return (t == HFC_PIXEL_U8 || t == HFC_PIXEL_U16) ? t : HFC_PIXEL_U16;
    case KIND_EXR:
      if (exr_half) return HFC_PIXEL_F16;
      return t == HFC_PIXEL_F16 ? HFC_PIXEL_F16 : HFC_PIXEL_F32;
    case KIND_TIFF:
      return t == HFC_PIXEL_F16 ? HFC_PIXEL_F32 : t; /* half TIFF is unportable */
    case KIND_OTHER:
      break;
  }
  return t; /* OIIO converts to what the format holds */
}

int hfc_image_write(const char *path, const hfc_image *img, const hfc_image_write_opts *opts) {
  hfc_image_write_opts o = opts ? *opts : hfc_image_write_opts_default();
  HFC_RETURN_ERROR_IF(!path || !*path, HFC_EINVAL, "empty output path");
  HFC_FORWARD_IF_ERROR(check_image(path, img));
  HFC_RETURN_ERROR_IF(o.jpeg_quality < 0 || o.jpeg_quality > 100, HFC_EINVAL,
                      "%s: JPEG quality %d is not in 1..100", path, o.jpeg_quality);
  HFC_RETURN_ERROR_IF(o.png_compression < -1 || o.png_compression > 9, HFC_EINVAL,
                      "%s: PNG compression level %d is not in 0..9", path, o.png_compression);
  file_kind k = kind_of(path);
  hfc_pixel_type t = stored_type(k, img->type, o.exr_half);
  hfc_image *conv = NULL;
  hfc_atomic_file *af = NULL;
  int rc;
  const hfc_image *src = img;
  if (t != img->type) {
    HFC_CHECK_GOTO(rc, hfc_image_convert(img, t, &conv), out);
    src = conv;
  }
  size_t ss = hfc_pixel_type_size(t);
  hfc_oiio_write_desc d;
  d.width = src->width;
  d.height = src->height;
  /* JPEG has no alpha: skip it through the pixel stride rather than copying. */
  d.channels = (k == KIND_JPEG && (src->channels == 2 || src->channels == 4)) ? src->channels - 1
                                                                              : src->channels;
  d.type = t;
  d.data = src->data;
  d.pixel_stride = (size_t)src->channels * ss;
  d.row_stride = src->stride;
  d.jpeg_quality = o.jpeg_quality ? o.jpeg_quality : 95;
  d.png_compression = o.png_compression >= 0 ? o.png_compression : 6;
  HFC_CHECK_GOTO(rc, hfc_atomic_open(path, &af), out);
  HFC_CHECK_GOTO(rc, hfc_atomic_close_stream(af), out);
  HFC_CHECK_GOTO(rc, hfc_oiio_write(path, hfc_atomic_tmp_path(af), path, &d), out);
  rc = hfc_atomic_commit(af);
  af = NULL;
out:
  hfc_atomic_abort(af);
  hfc_image_free(conv);
  return rc;
}
