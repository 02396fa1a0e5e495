/* BVH parser: a whitespace tokenizer with line numbers for the HIERARCHY (an explicit stack, no
 * recursion, so a hostile nesting depth cannot overflow the C stack) and a line-based reader for
 * the MOTION block, so that a short or long frame line is reported at its own line. */
#include "character/hfc_bvh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_textscan.h"

typedef struct scan {
  const char *p, *end;
  const char *label;
  long line;
} scan;

static int is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

/* Next whitespace-separated token; len 0 at end of input. Counts newlines into s->line. */
static void next_token(scan *s, const char **tok, size_t *len) {
  while (s->p < s->end && is_space(*s->p)) {
    if (*s->p == '\n') s->line++;
    s->p++;
  }
  *tok = s->p;
  while (s->p < s->end && !is_space(*s->p)) s->p++;
  *len = (size_t)(s->p - *tok);
}

static int tok_is(const char *tok, size_t len, const char *word) {
  size_t n = strlen(word);
  return len == n && memcmp(tok, word, n) == 0;
}

static int expect_number(scan *s, const char *what, double *v) {
  const char *tok;
  size_t len;
  char show[48];
  next_token(s, &tok, &len);
  if (len == 0)
    return hfc_error_set(HFC_EFORMAT, "%s:%ld: file ends where %s was expected", s->label, s->line,
                         what);
  if (hfc__parse_double(tok, len, v) < 0)
    return hfc_error_set(HFC_EFORMAT, "%s:%ld: '%s' is not a number (%s)", s->label, s->line,
                         hfc__show_token(tok, len, show), what);
  if (!isfinite(*v))
    return hfc_error_set(HFC_ERANGE, "%s:%ld: %s is not finite", s->label, s->line, what);
  return HFC_OK;
}

static int expect_word(scan *s, const char *word) {
  const char *tok;
  size_t len;
  char show[48];
  next_token(s, &tok, &len);
  if (len == 0)
    return hfc_error_set(HFC_EFORMAT, "%s:%ld: file ends where '%s' was expected", s->label,
                         s->line, word);
  if (!tok_is(tok, len, word))
    return hfc_error_set(HFC_EFORMAT, "%s:%ld: '%s' where '%s' was expected", s->label, s->line,
                         hfc__show_token(tok, len, show), word);
  return HFC_OK;
}

static int channel_kind(const char *tok, size_t len) {
  static const char *names[6] = {"Xposition", "Yposition", "Zposition",
                                 "Xrotation", "Yrotation", "Zrotation"};
  for (int k = 0; k < 6; k++)
    if (tok_is(tok, len, names[k])) return k;
  return -1;
}

void hfc_bvh_free(hfc_bvh *b) {
  if (!b) return;
  free(b->names);
  free(b->parents);
  free(b->offsets);
  free(b->n_channels);
  free(b->channels);
  free(b->channel_offsets);
  free(b->end_parents);
  free(b->end_offsets);
  free(b->values);
  free(b);
}

/* Growable per-joint arrays while the hierarchy is read. */
static int grow_joints(hfc_bvh *b, size_t *cap) {
  if (b->n_joints < *cap) return HFC_OK;
  size_t nc = *cap ? *cap * 2 : 32;
  void *p;
#define GROW(field, per)                                         \
  p = hfc_realloc_array(b->field, nc * (per), sizeof *b->field); \
  if (!p) return HFC_ENOMEM;                                     \
  b->field = p;
  GROW(names, 1)
  GROW(parents, 1)
  GROW(offsets, 3)
  GROW(n_channels, 1)
  GROW(channels, 1)
#undef GROW
  *cap = nc;
  return HFC_OK;
}

static int add_end_site(hfc_bvh *b, size_t *cap, int32_t parent, const double off[3]) {
  if (b->n_end_sites == *cap) {
    size_t nc = *cap ? *cap * 2 : 16;
    int32_t *ep = hfc_realloc_array(b->end_parents, nc, sizeof *ep);
    if (!ep) return HFC_ENOMEM;
    b->end_parents = ep;
    double *eo = hfc_realloc_array(b->end_offsets, 3 * nc, sizeof *eo);
    if (!eo) return HFC_ENOMEM;
    b->end_offsets = eo;
    *cap = nc;
  }
  b->end_parents[b->n_end_sites] = parent;
  memcpy(b->end_offsets + 3 * b->n_end_sites, off, 3 * sizeof *off);
  b->n_end_sites++;
  return HFC_OK;
}

/* Reads "{ OFFSET x y z [CHANNELS n ...] (JOINT ... | End Site {...})* }" for every joint,
 * starting after the ROOT keyword. */
static int parse_hierarchy(scan *s, hfc_bvh *b, double scale) {
  size_t cap = 0, end_cap = 0;
  int32_t *stack = NULL; /* open joints; -2 marks an End Site block */
  size_t depth = 0;
  int rc = HFC_OK;
  const char *tok;
  size_t len;
  char show[48];
  int first = 1;
  HFC_NEW_ARRAY(stack, HFC_BVH_MAX_JOINTS + 2);
  if (!stack) return HFC_ENOMEM;

  for (;;) {
    /* At this point the keyword ROOT / JOINT has been consumed (first: ROOT). */
    next_token(s, &tok, &len);
    if (len == 0)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: joint name missing", s->label, s->line);
    if (len >= HFC_CHARACTER_NAME_MAX)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: joint name '%s' longer than %d bytes", s->label,
                    s->line, hfc__show_token(tok, len, show), HFC_CHARACTER_NAME_MAX - 1);
    for (size_t k = 0; k < len; k++)
      if ((unsigned char)tok[k] < 0x20 || tok[k] == 0x7f)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: joint name '%s' has a control byte", s->label,
                      s->line, hfc__show_token(tok, len, show));
    if (b->n_joints >= HFC_BVH_MAX_JOINTS)
      HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s:%ld: more than %d joints", s->label, s->line,
                    HFC_BVH_MAX_JOINTS);
    HFC_CHECK_GOTO(rc, grow_joints(b, &cap), out);
    size_t j = b->n_joints;
    /* Whole rows zeroed, so two parses of the same file compare equal byte for byte. */
    memset(b->names[j], 0, sizeof b->names[j]);
    memset(b->channels[j], 0, sizeof b->channels[j]);
    memcpy(b->names[j], tok, len);
    b->names[j][len] = '\0';
    for (size_t k = 0; k < j; k++)
      if (strcmp(b->names[k], b->names[j]) == 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: joint name '%s' used twice", s->label, s->line,
                      b->names[j]);
    b->parents[j] = first ? -1 : stack[depth - 1];
    first = 0;
    b->n_channels[j] = 0;
    b->n_joints++;
    HFC_CHECK_GOTO(rc, expect_word(s, "{"), out);
    stack[depth++] = (int32_t)j;
    HFC_CHECK_GOTO(rc, expect_word(s, "OFFSET"), out);
    for (int k = 0; k < 3; k++) {
      HFC_CHECK_GOTO(rc, expect_number(s, "an OFFSET value", &b->offsets[3 * j + k]), out);
      b->offsets[3 * j + k] *= scale;
    }
    /* Body of the joint: CHANNELS, children, End Sites, closing brace. */
    for (;;) {
      next_token(s, &tok, &len);
      if (len == 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: file ends inside joint '%s'", s->label,
                      s->line, b->names[stack[depth - 1]]);
      if (tok_is(tok, len, "CHANNELS")) {
        int32_t cj = stack[depth - 1];
        double nd;
        if (b->n_channels[cj] != 0)
          HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: second CHANNELS line in joint '%s'",
                        s->label, s->line, b->names[cj]);
        HFC_CHECK_GOTO(rc, expect_number(s, "a channel count", &nd), out);
        if (nd != floor(nd) || nd < 1 || nd > 6)
          HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: channel count %g (1 to 6 allowed)", s->label,
                        s->line, nd);
        int nch = (int)nd;
        for (int c = 0; c < nch; c++) {
          next_token(s, &tok, &len);
          int kind = channel_kind(tok, len);
          if (kind < 0)
            HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: unknown channel '%s' in joint '%s'",
                          s->label, s->line,
                          len ? hfc__show_token(tok, len, show) : "(end of file)", b->names[cj]);
          for (int e = 0; e < c; e++)
            if (b->channels[cj][e] == kind)
              HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: channel '%s' twice in joint '%s'",
                            s->label, s->line, hfc__show_token(tok, len, show), b->names[cj]);
          b->channels[cj][c] = (uint8_t)kind;
        }
        b->n_channels[cj] = (uint8_t)nch;
      } else if (tok_is(tok, len, "JOINT")) {
        break; /* the outer loop reads the child */
      } else if (tok_is(tok, len, "End")) {
        double off[3];
        HFC_CHECK_GOTO(rc, expect_word(s, "Site"), out);
        HFC_CHECK_GOTO(rc, expect_word(s, "{"), out);
        HFC_CHECK_GOTO(rc, expect_word(s, "OFFSET"), out);
        for (int k = 0; k < 3; k++) {
          HFC_CHECK_GOTO(rc, expect_number(s, "an End Site OFFSET value", &off[k]), out);
          off[k] *= scale;
        }
        HFC_CHECK_GOTO(rc, expect_word(s, "}"), out);
        HFC_CHECK_GOTO(rc, add_end_site(b, &end_cap, stack[depth - 1], off), out);
      } else if (tok_is(tok, len, "}")) {
        depth--;
        if (depth == 0) goto out; /* the root is closed: hierarchy done */
      } else {
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: unexpected '%s' in joint '%s'", s->label,
                      s->line, hfc__show_token(tok, len, show), b->names[stack[depth - 1]]);
      }
    }
  }
out:
  free(stack);
  return rc;
}

/* Bounds of the next line [*a, *b) without its line ending; returns 0 at end of input. */
static int next_line(scan *s, const char **a, const char **b) {
  if (s->p >= s->end) return 0;
  *a = s->p;
  const char *nl = memchr(s->p, '\n', (size_t)(s->end - s->p));
  *b = nl ? nl : s->end;
  s->p = nl ? nl + 1 : s->end;
  s->line++;
  return 1;
}

static int parse_motion(scan *s, hfc_bvh *b, double scale) {
  const char *tok;
  size_t len;
  char show[48];
  double nf;
  HFC_FORWARD_IF_ERROR(expect_word(s, "MOTION"));
  HFC_FORWARD_IF_ERROR(expect_word(s, "Frames:"));
  HFC_FORWARD_IF_ERROR(expect_number(s, "the frame count", &nf));
  if (nf != floor(nf) || nf < 0 || nf > HFC_BVH_MAX_FRAMES)
    return hfc_error_set(HFC_ERANGE, "%s:%ld: frame count %g (0 to %d allowed)", s->label, s->line,
                         nf, HFC_BVH_MAX_FRAMES);
  HFC_FORWARD_IF_ERROR(expect_word(s, "Frame"));
  HFC_FORWARD_IF_ERROR(expect_word(s, "Time:"));
  HFC_FORWARD_IF_ERROR(expect_number(s, "the frame time", &b->frame_time));
  if (b->frame_time < 0)
    return hfc_error_set(HFC_ERANGE, "%s:%ld: negative frame time %g", s->label, s->line,
                         b->frame_time);
  b->n_frames = (size_t)nf;
  if (b->n_values && b->n_frames > HFC_BVH_MAX_VALUES / b->n_values)
    return hfc_error_set(HFC_ERANGE, "%s:%ld: %zu frames of %zu values is more than %zu values",
                         s->label, s->line, b->n_frames, b->n_values, HFC_BVH_MAX_VALUES);
  HFC_NEW_ARRAY(b->values, b->n_frames * b->n_values);
  if (!b->values) return hfc__enomem_name_file(HFC_ENOMEM, s->label);

  /* The rest of the Frame Time line must be empty. */
  const char *la, *lb;
  if (next_line(s, &la, &lb)) {
    s->line--; /* the tokenizer already counted nothing past "Time: x"; this is that line */
    for (const char *q = la; q < lb; q++)
      if (!is_space(*q))
        return hfc_error_set(HFC_EFORMAT, "%s:%ld: text after the frame time", s->label, s->line);
  }
  uint8_t *is_pos = NULL;
  HFC_NEW_ZEROED(is_pos, b->n_values ? b->n_values : 1);
  if (!is_pos) return HFC_ENOMEM;
  for (size_t j = 0; j < b->n_joints; j++)
    for (int c = 0; c < b->n_channels[j]; c++)
      is_pos[b->channel_offsets[j] + (size_t)c] = b->channels[j][c] <= HFC_BVH_ZPOS;

  int rc = HFC_OK;
  size_t f = 0;
  while (next_line(s, &la, &lb)) {
    const char *q = la;
    size_t k = 0;
    for (;;) {
      while (q < lb && is_space(*q)) q++;
      if (q >= lb) break;
      tok = q;
      while (q < lb && !is_space(*q)) q++;
      len = (size_t)(q - tok);
      if (f >= b->n_frames)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: more frame lines than 'Frames: %zu'", s->label,
                      s->line, b->n_frames);
      if (k >= b->n_values)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: more than %zu values on frame %zu", s->label,
                      s->line, b->n_values, f);
      double v;
      if (hfc__parse_double(tok, len, &v) < 0)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: '%s' is not a number (frame %zu value %zu)",
                      s->label, s->line, hfc__show_token(tok, len, show), f, k);
      if (!isfinite(v))
        HFC_FAIL_GOTO(rc, out, HFC_ERANGE, "%s:%ld: non-finite value '%s' (frame %zu value %zu)",
                      s->label, s->line, hfc__show_token(tok, len, show), f, k);
      b->values[f * b->n_values + k] = is_pos[k] ? v * scale : v;
      k++;
    }
    if (k == 0) continue; /* blank line */
    if (k != b->n_values)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: %zu values on frame %zu, expected %zu", s->label,
                    s->line, k, f, b->n_values);
    f++;
  }
  if (f != b->n_frames)
    HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%ld: motion truncated: %zu of %zu frames", s->label,
                  s->line, f, b->n_frames);
out:
  free(is_pos);
  return rc;
}

int hfc_bvh_parse(const void *buf, size_t n, const char *label, const hfc_bvh_opts *opts,
                  hfc_bvh **out) {
  *out = NULL;
  double scale = (opts && opts->scale != 0) ? opts->scale : 1.0;
  if (!isfinite(scale) || scale < 0)
    return hfc_error_set(HFC_EINVAL, "%s: scale %g must be positive", label, scale);
  scan s = {(const char *)buf, (const char *)buf + n, label, 1};
  hfc_bvh *b = hfc_calloc_array(1, sizeof *b);
  if (!b) return HFC_ENOMEM;
  int rc;
  HFC_CHECK_GOTO(rc, expect_word(&s, "HIERARCHY"), fail);
  HFC_CHECK_GOTO(rc, expect_word(&s, "ROOT"), fail);
  HFC_CHECK_GOTO(rc, parse_hierarchy(&s, b, scale), fail);
  HFC_NEW_ARRAY(b->channel_offsets, b->n_joints + 1);
  if (!b->channel_offsets) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", label);
  b->channel_offsets[0] = 0;
  for (size_t j = 0; j < b->n_joints; j++)
    b->channel_offsets[j + 1] = b->channel_offsets[j] + b->n_channels[j];
  b->n_values = b->channel_offsets[b->n_joints];
  HFC_CHECK_GOTO(rc, parse_motion(&s, b, scale), fail);
  *out = b;
  return HFC_OK;
fail:
  hfc_bvh_free(b);
  return hfc__enomem_name_file(rc, label);
}

int hfc_bvh_read(const char *path, const hfc_bvh_opts *opts, hfc_bvh **out) {
  uint8_t *buf;
  size_t n;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, (size_t)1 << 30, &buf, &n));
  int rc = hfc_bvh_parse(buf, n, path, opts, out);
  free(buf);
  return rc;
}

int32_t hfc_bvh_find(const hfc_bvh *b, const char *name) {
  for (size_t j = 0; j < b->n_joints; j++)
    if (strcmp(b->names[j], name) == 0) return (int32_t)j;
  return -1;
}

static void mat3_mul(const double *A, const double *B, double *C) {
  double T[9];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      T[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
  memcpy(C, T, sizeof T);
}

void hfc_bvh_local(const hfc_bvh *b, size_t frame, size_t j, double R[9], double p[3]) {
  const double *v =
      frame == HFC_BVH_ZERO_POSE ? NULL : b->values + frame * b->n_values + b->channel_offsets[j];
  double M[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double t[3] = {b->offsets[3 * j], b->offsets[3 * j + 1], b->offsets[3 * j + 2]};
  for (int c = 0; v && c < b->n_channels[j]; c++) {
    int kind = b->channels[j][c];
    if (kind <= HFC_BVH_ZPOS) {
      t[kind] += v[c];
      continue;
    }
    double a = v[c] * (M_PI / 180.0), ca = cos(a), sa = sin(a);
    double E[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    int ax = kind - HFC_BVH_XROT, i1 = (ax + 1) % 3, i2 = (ax + 2) % 3;
    E[3 * i1 + i1] = ca;
    E[3 * i1 + i2] = -sa;
    E[3 * i2 + i1] = sa;
    E[3 * i2 + i2] = ca;
    mat3_mul(M, E, M);
  }
  if (R) memcpy(R, M, sizeof M);
  if (p) memcpy(p, t, sizeof t);
}

void hfc_bvh_root_translation(const hfc_bvh *b, size_t frame, double p[3]) {
  hfc_bvh_local(b, frame, 0, NULL, p);
}

void hfc_bvh_world(const hfc_bvh *b, size_t frame, double *W) {
  for (size_t j = 0; j < b->n_joints; j++) {
    double R[9], p[3], *G = W + 16 * j;
    hfc_bvh_local(b, frame, j, R, p);
    double L[16] = {R[0], R[1], R[2], p[0], R[3], R[4], R[5], p[1],
                    R[6], R[7], R[8], p[2], 0,    0,    0,    1};
    if (b->parents[j] < 0) {
      memcpy(G, L, sizeof L);
      continue;
    }
    const double *P = W + 16 * (size_t)b->parents[j];
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 4; c++)
        G[4 * r + c] = P[4 * r] * L[c] + P[4 * r + 1] * L[4 + c] + P[4 * r + 2] * L[8 + c] +
                       (c == 3 ? P[4 * r + 3] : 0.0);
    }
    G[12] = G[13] = G[14] = 0;
    G[15] = 1;
  }
}

int hfc_bvh_to_skeleton(const hfc_bvh *b, hfc_skeleton *s) {
  size_t n_dofs = 0;
  for (size_t j = 0; j < b->n_joints; j++)
    for (int c = 0; c < b->n_channels[j]; c++) n_dofs += b->channels[j][c] >= HFC_BVH_XROT;
  memset(s, 0, sizeof *s);
  HFC_FORWARD_IF_ERROR(hfc_skeleton_alloc(s, b->n_joints, n_dofs));
  size_t d = 0;
  for (size_t j = 0; j < b->n_joints; j++) {
    memcpy(s->names[j], b->names[j], HFC_CHARACTER_NAME_MAX);
    s->parents[j] = b->parents[j];
    for (int k = 0; k < 3; k++) s->rest_local[16 * j + 4 * k + 3] = b->offsets[3 * j + k];
    s->dof_offsets[j] = (uint32_t)d;
    for (int c = 0; c < b->n_channels[j]; c++) {
      int kind = b->channels[j][c];
      if (kind < HFC_BVH_XROT) continue;
      hfc_dof *dof = &s->dofs[d++];
      dof->axis[0] = dof->axis[1] = dof->axis[2] = 0;
      dof->axis[kind - HFC_BVH_XROT] = 1;
      dof->lo = -INFINITY;
      dof->hi = INFINITY;
    }
  }
  s->dof_offsets[b->n_joints] = (uint32_t)d;
  return HFC_OK;
}
