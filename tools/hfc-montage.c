/* hfc-montage: a contact sheet of any images (masks, photos, distance transforms) as one RGB
 * image, for eyeballing a stage's output.
 *
 * Each input is mapped to display values (integers: full scale is white; float colour: clamped
 * to 0..1; single-channel float data: divided by its largest finite value, +inf white), its
 * alpha composited over the grey background, box-filtered (or, when enlarging, sampled nearest)
 * to fit its tile with the aspect ratio kept, and centred. Tiles are filled row by row. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_path.h"
#include "io/hfc_image_io.h"

#define GAP 4          /* pixels between tiles and around the sheet */
#define BACKGROUND 0.5 /* grey */
#define LABEL_H 10     /* label strip under a tile: 7-pixel glyphs plus margins */

struct cmdline {
  int cols;
  const char *tile;
  int label;
  const char *out;
};

static struct cmdline cmd = {0, "256x256", 0, NULL};

static const hfc_opt OPTS[] = {{"output", 'o', HFC_OPT_STRING, &cmd.out, "SHEET",
                                "output image (PNG recommended); required", NULL, 0, 0},
                               {"cols", 'c', HFC_OPT_INT, &cmd.cols, "N",
                                "tiles per row (default: ceil(sqrt(inputs)))", NULL, 1, 4096},
                               {"tile", 't', HFC_OPT_STRING, &cmd.tile, "WxH",
                                "tile size in pixels (default 256x256)", NULL, 0, 0},
                               {"label", 'l', HFC_OPT_FLAG, &cmd.label, NULL,
                                "print each input's file name under its tile", NULL, 0, 0},
                               {0}};

static const hfc_tool TOOL = {
    "hfc-montage",
    "tile images into one RGB contact sheet",
    "hfc-montage [options] -o SHEET IN...",
    "Inputs may be any image the library reads (8/16-bit, half, float; 1 to 4 channels).\n"
    "Integer images show full scale as white; float colour images are clamped to 0..1;\n"
    "single-channel float images (distance transforms) are divided by their largest finite\n"
    "value, with +inf shown white and NaN black. Alpha is composited over the grey\n"
    "background. Each image is shrunk (box filter) or enlarged (nearest) to fit its tile,\n"
    "keeping its aspect ratio.",
    "hfc-montage --cols 4 --tile 320x240 --label -o sheet.png masks/cam*/000012.png",
    OPTS,
    1,
    -1};

/* ---- a 5x7 font for labels: digits, letters (upper case shapes) and a little punctuation ---- */

static const char GLYPH_CHARS[] = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ._-/+=%#()[]:?";
/* One byte per row, the top 5 bits used (bit 4 is the leftmost column). */
static const uint8_t GLYPHS[][7] = {
    {14, 17, 19, 21, 25, 17, 14}, {4, 12, 4, 4, 4, 4, 14},      {14, 17, 1, 2, 4, 8, 31},
    {31, 2, 4, 2, 1, 17, 14},     {2, 6, 10, 18, 31, 2, 2},     {31, 16, 30, 1, 1, 17, 14},
    {6, 8, 16, 30, 17, 17, 14},   {31, 1, 2, 4, 8, 8, 8},       {14, 17, 17, 14, 17, 17, 14},
    {14, 17, 17, 15, 1, 2, 12},   {14, 17, 17, 31, 17, 17, 17}, {30, 17, 17, 30, 17, 17, 30},
    {14, 17, 16, 16, 16, 17, 14}, {28, 18, 17, 17, 17, 18, 28}, {31, 16, 16, 30, 16, 16, 31},
    {31, 16, 16, 30, 16, 16, 16}, {14, 17, 16, 23, 17, 17, 15}, {17, 17, 17, 31, 17, 17, 17},
    {14, 4, 4, 4, 4, 4, 14},      {7, 2, 2, 2, 2, 18, 12},      {17, 18, 20, 24, 20, 18, 17},
    {16, 16, 16, 16, 16, 16, 31}, {17, 27, 21, 21, 17, 17, 17}, {17, 17, 25, 21, 19, 17, 17},
    {14, 17, 17, 17, 17, 17, 14}, {30, 17, 17, 30, 16, 16, 16}, {14, 17, 17, 17, 21, 18, 13},
    {30, 17, 17, 30, 20, 18, 17}, {15, 16, 16, 14, 1, 1, 30},   {31, 4, 4, 4, 4, 4, 4},
    {17, 17, 17, 17, 17, 17, 14}, {17, 17, 17, 17, 17, 10, 4},  {17, 17, 17, 21, 21, 21, 10},
    {17, 17, 10, 4, 10, 17, 17},  {17, 17, 10, 4, 4, 4, 4},     {31, 1, 2, 4, 8, 16, 31},
    {0, 0, 0, 0, 0, 12, 12},      {0, 0, 0, 0, 0, 0, 31},       {0, 0, 0, 31, 0, 0, 0},
    {1, 1, 2, 4, 8, 16, 16},      {0, 4, 4, 31, 4, 4, 0},       {0, 0, 31, 0, 31, 0, 0},
    {24, 25, 2, 4, 8, 19, 3},     {10, 10, 31, 10, 31, 10, 10}, {2, 4, 8, 8, 8, 4, 2},
    {8, 4, 2, 2, 2, 4, 8},        {14, 8, 8, 8, 8, 8, 14},      {14, 2, 2, 2, 2, 2, 14},
    {0, 12, 12, 0, 12, 12, 0},    {14, 17, 1, 2, 4, 0, 4}};

_Static_assert(sizeof GLYPHS / sizeof GLYPHS[0] == sizeof GLYPH_CHARS - 1, "one glyph per char");

static const uint8_t *glyph(char ch) {
  if (ch >= 'a' && ch <= 'z') ch = (char)(ch - 'a' + 'A');
  const char *p = strchr(GLYPH_CHARS, ch);
  if (!p || !ch) p = strchr(GLYPH_CHARS, '?');
  return GLYPHS[p - GLYPH_CHARS];
}

/* Draws text in white with its left edge at x0, cut at x_end. */
static void draw_text(hfc_image *sheet, int x0, int y0, int x_end, const char *text) {
  for (int i = 0; text[i]; i++) {
    int gx = x0 + 6 * i;
    if (gx + 5 > x_end) break;
    const uint8_t *g = glyph(text[i]);
    for (int r = 0; r < 7; r++) {
      uint8_t *row = hfc_image_row(sheet, y0 + r);
      for (int c = 0; c < 5; c++)
        if (g[r] & (16 >> c)) memset(row + 3 * (size_t)(gx + c), 255, 3);
    }
  }
}

/* ---- display mapping ---- */

/* Display value in 0..1: +inf (and anything above 1 after scaling) white, NaN and -inf black. */
static float show(float v, float scale) {
  if (isnan(v)) return 0.0f;
  if (isinf(v)) return v > 0 ? 1.0f : 0.0f;
  v *= scale;
  return v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f;
}

/* 1 / (largest finite value of channel 0), or 1 when there is none above 0. */
static float data_scale(const hfc_image *img) {
  float mx = 0.0f;
  size_t c = (size_t)img->channels;
  for (int32_t y = 0; y < img->height; y++) {
    const void *row = hfc_image_row(img, y);
    for (int32_t x = 0; x < img->width; x++) {
      float v = hfc_image_sample_f32(row, (size_t)x * c, img->type);
      if (isfinite(v) && v > mx) mx = v;
    }
  }
  return mx > 0.0f ? 1.0f / mx : 1.0f;
}

/* Composited RGB of pixel (x, y). */
static void pixel_rgb(const hfc_image *img, int32_t x, int32_t y, float scale, float rgb[3]) {
  const void *row = hfc_image_row(img, y);
  int c = img->channels;
  size_t i = (size_t)x * (size_t)c;
  float a = (c == 2 || c == 4) ? show(hfc_image_sample_f32(row, i + (size_t)c - 1, img->type), 1.0f)
                               : 1.0f;
  for (int k = 0; k < 3; k++) {
    float v = show(hfc_image_sample_f32(row, i + (size_t)(c >= 3 ? k : 0), img->type), scale);
    rgb[k] = a * v + (1.0f - a) * (float)BACKGROUND;
  }
}

/* Paints img into the sheet rectangle (x0, y0, tw, th), fitted and centred. */
static void paint_tile(hfc_image *sheet, const hfc_image *img, int x0, int y0, int tw, int th) {
  int is_data = (img->type == HFC_PIXEL_F16 || img->type == HFC_PIXEL_F32) && img->channels <= 2;
  float scale = is_data ? data_scale(img) : 1.0f;
  double s = fmin((double)tw / img->width, (double)th / img->height);
  int dw = (int)lround(img->width * s), dh = (int)lround(img->height * s);
  dw = dw < 1 ? 1 : (dw > tw ? tw : dw);
  dh = dh < 1 ? 1 : (dh > th ? th : dh);
  int ox = x0 + (tw - dw) / 2, oy = y0 + (th - dh) / 2;
  for (int dy = 0; dy < dh; dy++) {
    int32_t sy0 = (int32_t)((int64_t)dy * img->height / dh);
    int32_t sy1 = (int32_t)((int64_t)(dy + 1) * img->height / dh);
    if (sy1 <= sy0) sy1 = sy0 + 1;
    uint8_t *out = (uint8_t *)hfc_image_row(sheet, oy + dy) + 3 * (size_t)ox;
    for (int dx = 0; dx < dw; dx++, out += 3) {
      int32_t sx0 = (int32_t)((int64_t)dx * img->width / dw);
      int32_t sx1 = (int32_t)((int64_t)(dx + 1) * img->width / dw);
      if (sx1 <= sx0) sx1 = sx0 + 1;
      double acc[3] = {0, 0, 0};
      for (int32_t y = sy0; y < sy1; y++)
        for (int32_t x = sx0; x < sx1; x++) {
          float rgb[3];
          pixel_rgb(img, x, y, scale, rgb);
          acc[0] += rgb[0], acc[1] += rgb[1], acc[2] += rgb[2];
        }
      double inv = 1.0 / ((double)(sy1 - sy0) * (double)(sx1 - sx0));
      for (int k = 0; k < 3; k++) out[k] = (uint8_t)lrint(acc[k] * inv * 255.0);
    }
  }
}

static int parse_tile(const char *s, int *w, int *h) {
  char *end;
  long a = strtol(s, &end, 10);
  int ok = end != s && (*end == 'x' || *end == 'X');
  long b = ok ? strtol(end + 1, &end, 10) : 0;
  ok = ok && *end == '\0' && a >= 8 && a <= 4096 && b >= 8 && b <= 4096;
  HFC_RETURN_ERROR_IF(!ok, HFC_EINVAL, "--tile: \"%s\" is not WxH with 8 <= W, H <= 4096", s);
  *w = (int)a;
  *h = (int)b;
  return HFC_OK;
}

/* A failure inside the parallel loop, kept for the main thread (messages are thread-local). */
struct failure {
  int code;
  char *message;
};

static int run(char **inputs, int n, int tw, int th) {
  int cols = cmd.cols > 0 ? cmd.cols : (int)ceil(sqrt((double)n));
  if (cols > n) cols = n;
  int rows = (n + cols - 1) / cols;
  int cell_h = th + (cmd.label ? LABEL_H : 0);
  int64_t sw = (int64_t)cols * (tw + GAP) + GAP, sh = (int64_t)rows * (cell_h + GAP) + GAP;
  HFC_RETURN_ERROR_IF(sw > HFC_IMAGE_MAX_DIM || sh > HFC_IMAGE_MAX_DIM, HFC_ERANGE,
                      "%s: sheet of %dx%d tiles of %dx%d would exceed %d pixels a side", cmd.out,
                      cols, rows, tw, th, HFC_IMAGE_MAX_DIM);
  hfc_image *sheet = NULL;
  struct failure *fails = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_image_create((int32_t)sw, (int32_t)sh, 3, HFC_PIXEL_U8, &sheet), out);
  memset(sheet->data, (int)lrint(BACKGROUND * 255.0), sheet->stride * (size_t)sheet->height);
  HFC_NEW_ZEROED(fails, (size_t)n);
  if (!fails) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");

    /* Tiles are disjoint, so threads paint straight into the sheet. */
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < n; i++) {
    hfc_image *img = NULL;
    int r = hfc_image_read(inputs[i], &img);
    if (r < 0) {
      fails[i].code = r;
      fails[i].message = hfc_strdup(hfc_error_message());
      continue;
    }
    int x0 = GAP + (i % cols) * (tw + GAP), y0 = GAP + (i / cols) * (cell_h + GAP);
    paint_tile(sheet, img, x0, y0, tw, th);
    if (cmd.label) draw_text(sheet, x0 + 1, y0 + th + 2, x0 + tw, hfc_path_basename(inputs[i]));
    hfc_image_free(img);
  }
  for (int i = 0; i < n; i++) /* the first bad input in argument order */
    if (fails[i].code < 0)
      HFC_FAIL_GOTO(rc, out, fails[i].code, "%s",
                    fails[i].message ? fails[i].message : "out of memory");
  HFC_CHECK_GOTO(rc, hfc_image_write(cmd.out, sheet, NULL), out);
out:
  if (fails)
    for (int i = 0; i < n; i++) free(fails[i].message);
  free(fails);
  hfc_image_free(sheet);
  return rc;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc == 0 && !cmd.out) rc = hfc_error_set(HFC_EINVAL, "-o SHEET is required (see --help)");
  int tw = 0, th = 0;
  if (rc == 0) rc = parse_tile(cmd.tile, &tw, &th);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (run(argv + argi, argc - argi, tw, th) < 0) return hfc_cli_fail(&TOOL);
  return 0;
}
