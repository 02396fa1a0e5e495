/* A one-pass, line-based reader of the OpenCV FileStorage YAML subset (io/hfc_cvyaml.h). Every
 * loop advances by at least one line or byte, so any input ends in time linear in its size. */
#include "io/hfc_cvyaml.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "io/hfc_textscan.h"

typedef enum vkind { V_NULL = 0, V_SCALAR, V_LIST, V_MAP } vkind;

typedef struct scalar {
  char *text; /* owned, NUL-terminated (unescaped for quoted scalars) */
  int quoted;
  int line;
} scalar;

typedef struct field field;

typedef struct value {
  vkind kind;
  int line;
  scalar s;        /* V_SCALAR */
  size_t n_items;  /* V_LIST */
  scalar *items;   /* owned */
  size_t n_fields; /* V_MAP: fields hold scalars or lists only */
  field *fields;   /* owned */
} value;

struct field {
  char *key; /* owned */
  value v;
};

struct hfc_cvyaml {
  char *label; /* owned */
  size_t n;
  field *top; /* owned, n entries */
};

/* One source line: indentation and the content with the comment and trailing blanks cut. */
typedef struct line {
  const char *p; /* content start (after the indentation) */
  size_t len;    /* content length; 0 for blank and comment-only lines */
  int indent;
  int no;        /* 1-based line number */
} line;

typedef struct parser {
  const char *label;
  line *lines; /* owned */
  size_t n_lines, cur;
} parser;

static int is_key_start(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
}
static int is_key_char(char c) { return is_key_start(c) || (c >= '0' && c <= '9') || c == '-'; }
static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

/* Content end of a line: a '#' at the start or after a blank, outside quotes, starts a
 * comment. An unterminated quote runs to the end of the line (the scalar parser reports it). */
static size_t content_len(const char *p, size_t n) {
  char q = 0;
  size_t end = n;
  for (size_t i = 0; i < n; i++) {
    char c = p[i];
    if (q == '"') {
      if (c == '\\' && i + 1 < n)
        i++;
      else if (c == '"')
        q = 0;
    } else if (q == '\'') {
      if (c == '\'') q = 0; /* '' re-opens on the next byte: same effect */
    } else if (c == '"' || c == '\'') {
      q = c;
    } else if (c == '#' && (i == 0 || is_blank(p[i - 1]))) {
      end = i;
      break;
    }
  }
  while (end > 0 && is_blank(p[end - 1])) end--;
  return end;
}

static int split_lines(parser *ps, const char *buf, size_t n) {
  size_t count = 1;
  for (size_t i = 0; i < n; i++) count += buf[i] == '\n';
  HFC_NEW_ARRAY(ps->lines, count);
  if (!ps->lines) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", ps->label);
  size_t i = 0;
  int no = 1;
  while (i <= n && ps->n_lines < count) {
    const char *nl = i < n ? memchr(buf + i, '\n', n - i) : NULL;
    size_t e = nl ? (size_t)(nl - buf) : n;
    size_t k = i;
    while (k < e && buf[k] == ' ') k++;
    HFC_RETURN_ERROR_IF(k < e && buf[k] == '\t', HFC_EFORMAT,
                        "%s:%d: a tab in the indentation (YAML indents with spaces)", ps->label, no);
    line *l = &ps->lines[ps->n_lines++];
    l->p = buf + k;
    l->len = content_len(buf + k, e - k);
    l->indent = (int)(k - i);
    l->no = no++;
    if (!nl) break;
    i = e + 1;
  }
  return 0;
}

/* Next line with content at or after ps->cur, or NULL. */
static const line *peek(parser *ps) {
  while (ps->cur < ps->n_lines && ps->lines[ps->cur].len == 0) ps->cur++;
  return ps->cur < ps->n_lines ? &ps->lines[ps->cur] : NULL;
}

static void free_value(value *v) {
  free(v->s.text);
  for (size_t i = 0; i < v->n_items; i++) free(v->items[i].text);
  free(v->items);
  for (size_t i = 0; i < v->n_fields; i++) {
    free(v->fields[i].key);
    free_value(&v->fields[i].v);
  }
  free(v->fields);
  memset(v, 0, sizeof *v);
}

static char *dup_n(const char *p, size_t n) {
  char *s = hfc_malloc_array(n + 1, 1);
  if (s) {
    memcpy(s, p, n);
    s[n] = '\0';
  }
  return s;
}

/* Parses one scalar at p[0..n). In flow context a plain scalar ends at ',' or ']'; in block
 * context it is the whole text. *used: bytes consumed (the closing quote included). */
static int parse_scalar(parser *ps, int no, const char *p, size_t n, int flow, scalar *out,
                        size_t *used) {
  memset(out, 0, sizeof *out);
  out->line = no;
  const char *lab = ps->label;
  HFC_RETURN_ERROR_IF(n == 0, HFC_EFORMAT, "%s:%d: a value is missing", lab, no);
  if (p[0] == '"' || p[0] == '\'') {
    char q = p[0];
    char *t = hfc_malloc_array(n, 1);
    if (!t) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
    size_t k = 0, i = 1;
    int closed = 0;
    while (i < n) {
      char c = p[i++];
      if (q == '\'' && c == '\'') {
        if (i < n && p[i] == '\'') {
          t[k++] = '\'';
          i++;
          continue;
        }
        closed = 1;
        break;
      }
      if (q == '"' && c == '"') {
        closed = 1;
        break;
      }
      if (q == '"' && c == '\\') {
        char e = i < n ? p[i++] : '\0';
        switch (e) {
          case '"': t[k++] = '"'; break;
          case '\\': t[k++] = '\\'; break;
          case '/': t[k++] = '/'; break;
          case 'n': t[k++] = '\n'; break;
          case 't': t[k++] = '\t'; break;
          default:
            free(t);
            return hfc_error_set(HFC_EFORMAT, "%s:%d: unsupported escape in a quoted string", lab,
                                 no);
        }
        continue;
      }
      t[k++] = c;
    }
    if (!closed) {
      free(t);
      return hfc_error_set(HFC_EFORMAT, "%s:%d: unterminated quoted string", lab, no);
    }
    t[k] = '\0';
    out->text = t;
    out->quoted = 1;
    *used = i;
    return 0;
  }
  HFC_RETURN_ERROR_IF(strchr("[]{}&*!|>%@`,", p[0]) != NULL || (p[0] == '-' && (n == 1 || p[1] == ' ')),
                      HFC_EFORMAT, "%s:%d: unsupported YAML value starting with '%c'", lab, no,
                      p[0]);
  size_t e = 0;
  if (flow)
    while (e < n && p[e] != ',' && p[e] != ']' && p[e] != '[' && p[e] != '{' && p[e] != '}') e++;
  else
    e = n;
  size_t t = e;
  while (t > 0 && is_blank(p[t - 1])) t--;
  for (size_t i = 0; i + 1 < t; i++)
    HFC_RETURN_ERROR_IF(p[i] == ':' && p[i + 1] == ' ', HFC_EFORMAT,
                        "%s:%d: a nested map is not supported here", lab, no);
  HFC_RETURN_ERROR_IF(t == 0, HFC_EFORMAT, "%s:%d: a value is missing", lab, no);
  out->text = dup_n(p, t);
  if (!out->text) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
  *used = e;
  return 0;
}

/* A block-context scalar: the whole text, with nothing after a closing quote. */
static int block_scalar(parser *ps, int no, const char *p, size_t n, scalar *out) {
  size_t used;
  HFC_FORWARD_IF_ERROR(parse_scalar(ps, no, p, n, 0, out, &used));
  while (used < n && is_blank(p[used])) used++;
  if (used < n) {
    free(out->text);
    out->text = NULL;
    return hfc_error_set(HFC_EFORMAT, "%s:%d: text after a quoted string", ps->label, no);
  }
  return 0;
}

static int push_item(parser *ps, value *v, size_t *cap, scalar *s) {
  if (v->n_items == *cap) {
    size_t nc = *cap ? 2 * *cap : 8;
    scalar *ni = hfc_realloc_array(v->items, nc, sizeof *ni);
    if (!ni) {
      free(s->text);
      return hfc_error_set(HFC_ENOMEM, "%s: out of memory", ps->label);
    }
    v->items = ni;
    *cap = nc;
  }
  v->items[v->n_items++] = *s;
  return 0;
}

/* A flow list starting at p (the '['), on line l; it may continue on lines indented deeper than
 * owner_indent. Joins the pieces, then splits the items. */
static int flow_list(parser *ps, const line *l, const char *p, size_t n, int owner_indent,
                     value *v) {
  const char *lab = ps->label;
  int no = l->no;
  char *buf = NULL;
  size_t len = 0, cap = 0, icap = 0;
  int rc = 0;
  /* Gather until the bracket closes outside quotes. */
  int depth = 0, closed = 0;
  char q = 0;
  const char *seg = p;
  size_t seg_n = n;
  for (;;) {
    if (len + seg_n + 2 > cap) {
      size_t nc = 2 * (len + seg_n + 2);
      char *nb = hfc_realloc_array(buf, nc, 1);
      if (!nb) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", lab);
      buf = nb;
      cap = nc;
    }
    for (size_t i = 0; i < seg_n && !closed; i++) {
      char c = seg[i];
      buf[len++] = c;
      if (q == '"') {
        if (c == '\\' && i + 1 < seg_n)
          buf[len++] = seg[++i];
        else if (c == '"')
          q = 0;
      } else if (q == '\'') {
        if (c == '\'') q = 0;
      } else if (c == '"' || c == '\'') {
        q = c;
      } else if (c == '[') {
        depth++;
        if (depth > 1) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: nested lists are not supported", lab, no);
      } else if (c == ']') {
        if (--depth == 0) {
          closed = 1;
          for (size_t k = i + 1; k < seg_n; k++)
            if (!is_blank(seg[k]))
              HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: text after the end of a list", lab,
                            no);
        }
      }
    }
    if (closed) break;
    buf[len++] = ' ';
    if (q) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: unterminated quoted string", lab, no);
    ps->cur++;
    const line *nx = peek(ps);
    if (!nx || nx->indent <= owner_indent)
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: the list opened here is not closed with ']'",
                    lab, l->no);
    no = nx->no;
    seg = nx->p;
    seg_n = nx->len;
  }
  ps->cur++;
  v->kind = V_LIST;
  v->line = l->no;
  /* Split: buf[0] is '['; the closing ']' is the last non-blank byte. */
  size_t i = 1;
  int want_item = 1, first = 1;
  for (;;) {
    while (i < len && is_blank(buf[i])) i++;
    if (i >= len) HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: malformed list", lab, l->no);
    if (buf[i] == ']') {
      if (want_item && !first)
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: a list item is missing before ']'", lab,
                      l->no);
      break;
    }
    if (!want_item) {
      if (buf[i] != ',')
        HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: expected ',' or ']' in a list", lab, l->no);
      i++;
      want_item = 1;
      continue;
    }
    if (buf[i] == ',')
      HFC_FAIL_GOTO(rc, out, HFC_EFORMAT, "%s:%d: a list item is missing before ','", lab, l->no);
    scalar s;
    size_t used;
    HFC_CHECK_GOTO(rc, parse_scalar(ps, l->no, buf + i, len - i, 1, &s, &used), out);
    HFC_CHECK_GOTO(rc, push_item(ps, v, &icap, &s), out);
    i += used;
    want_item = 0;
    first = 0;
  }
out:
  free(buf);
  return rc;
}

/* "- item" lines at the indentation of the first one. */
static int block_list(parser *ps, value *v) {
  const line *l = peek(ps);
  int ind = l->indent;
  size_t icap = 0;
  v->kind = V_LIST;
  v->line = l->no;
  while ((l = peek(ps)) && l->indent == ind && l->p[0] == '-') {
    HFC_RETURN_ERROR_IF(l->len < 2 || l->p[1] != ' ', HFC_EFORMAT,
                        "%s:%d: a list item needs a value after '- '", ps->label, l->no);
    size_t k = 2;
    while (k < l->len && is_blank(l->p[k])) k++;
    scalar s;
    HFC_FORWARD_IF_ERROR(block_scalar(ps, l->no, l->p + k, l->len - k, &s));
    HFC_FORWARD_IF_ERROR(push_item(ps, v, &icap, &s));
    ps->cur++;
  }
  HFC_RETURN_ERROR_IF(l && l->indent > ind, HFC_EFORMAT,
                      "%s:%d: unexpected indentation in a list", ps->label, l->no);
  HFC_RETURN_ERROR_IF(l && l->indent == ind && ind > 0, HFC_EFORMAT,
                      "%s:%d: expected a list item ('- ')", ps->label, l->no);
  return 0;
}

/* "key: rest" at the start of l->p: the key's length, or 0 when the line is not one. */
static size_t key_len(const line *l) {
  size_t k = 0;
  if (!is_key_start(l->p[0])) return 0;
  while (k < l->len && is_key_char(l->p[k])) k++;
  if (k >= l->len || l->p[k] != ':') return 0;
  if (k + 1 < l->len && !is_blank(l->p[k + 1])) return 0;
  return k;
}

/* The value after "key:" (rest = the text after the colon) of a field at indent ind. In a map
 * (nested = 1) only scalars and flow lists are allowed. */
static int field_value(parser *ps, const line *l, const char *rest, size_t n, int ind, int nested,
                       value *v) {
  const char *lab = ps->label;
  while (n > 0 && is_blank(*rest)) rest++, n--;
  v->line = l->no;
  if (n > 0 && rest[0] == '[') return flow_list(ps, l, rest, n, ind, v);
  HFC_RETURN_ERROR_IF(n > 0 && rest[0] == '{', HFC_EFORMAT,
                      "%s:%d: flow maps ('{ }') are not supported", lab, l->no);
  int tagged = 0;
  if (n > 0 && rest[0] == '!') {
    HFC_RETURN_ERROR_IF(nested || n != 15 || memcmp(rest, "!!opencv-matrix", 15) != 0,
                        HFC_EFORMAT, "%s:%d: unsupported YAML tag (only !!opencv-matrix)", lab,
                        l->no);
    tagged = 1;
    n = 0;
  }
  if (n > 0) {
    v->kind = V_SCALAR;
    ps->cur++;
    return block_scalar(ps, l->no, rest, n, &v->s);
  }
  ps->cur++;
  const line *nx = peek(ps);
  if (nested) {
    HFC_RETURN_ERROR_IF(nx && nx->indent > ind, HFC_EFORMAT,
                        "%s:%d: nesting deeper than one map is not supported", lab, nx->no);
    v->kind = V_NULL;
    return 0;
  }
  if (nx && nx->p[0] == '-' && !tagged && (nx->indent > 0 || nx->len == 1 || nx->p[1] == ' '))
    return block_list(ps, v);
  if (!nx || nx->indent == 0) {
    HFC_RETURN_ERROR_IF(tagged, HFC_EFORMAT, "%s:%d: !!opencv-matrix without its fields", lab,
                        l->no);
    v->kind = V_NULL;
    return 0;
  }
  /* A map one level deep: fields at the indentation of the first. */
  int mind = nx->indent;
  size_t fcap = 0;
  v->kind = V_MAP;
  const line *f;
  while ((f = peek(ps)) && f->indent >= mind) {
    HFC_RETURN_ERROR_IF(f->indent != mind, HFC_EFORMAT, "%s:%d: unexpected indentation", lab,
                        f->no);
    size_t k = key_len(f);
    HFC_RETURN_ERROR_IF(k == 0, HFC_EFORMAT, "%s:%d: expected 'name: value' in a map", lab,
                        f->no);
    for (size_t i = 0; i < v->n_fields; i++)
      HFC_RETURN_ERROR_IF(strlen(v->fields[i].key) == k && memcmp(v->fields[i].key, f->p, k) == 0,
                          HFC_EFORMAT, "%s:%d: duplicate key '%.*s'", lab, f->no, (int)k, f->p);
    if (v->n_fields == fcap) {
      size_t nc = fcap ? 2 * fcap : 4;
      field *nf = hfc_realloc_array(v->fields, nc, sizeof *nf);
      if (!nf) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
      v->fields = nf;
      fcap = nc;
    }
    field *fd = &v->fields[v->n_fields];
    memset(fd, 0, sizeof *fd);
    fd->key = dup_n(f->p, k);
    if (!fd->key) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
    v->n_fields++;
    HFC_FORWARD_IF_ERROR(field_value(ps, f, f->p + k + 1, f->len - k - 1, mind, 1, &fd->v));
  }
  return 0;
}

static int parse_top(parser *ps, hfc_cvyaml *y) {
  const char *lab = ps->label;
  size_t cap = 0;
  ps->cur = 1; /* line 1 is the %YAML directive */
  const line *l;
  while ((l = peek(ps))) {
    HFC_RETURN_ERROR_IF(l->indent > 0, HFC_EFORMAT,
                        "%s:%d: an indented line where a top-level key ('name:') was expected",
                        lab, l->no);
    if (l->len >= 3 && (memcmp(l->p, "---", 3) == 0 || memcmp(l->p, "...", 3) == 0)) {
      HFC_RETURN_ERROR_IF(l->len != 3, HFC_EFORMAT,
                          "%s:%d: text after a document marker ('---' or '...') is not supported",
                          lab, l->no);
      ps->cur++;
      continue;
    }
    HFC_RETURN_ERROR_IF(l->p[0] == '%', HFC_EFORMAT,
                        "%s:%d: a directive ('%%') is only supported on the first line", lab,
                        l->no);
    size_t k = key_len(l);
    HFC_RETURN_ERROR_IF(k == 0, HFC_EFORMAT,
                        "%s:%d: expected a top-level key ('name:') at the start of the line", lab,
                        l->no);
    for (size_t i = 0; i < y->n; i++)
      HFC_RETURN_ERROR_IF(strlen(y->top[i].key) == k && memcmp(y->top[i].key, l->p, k) == 0,
                          HFC_EFORMAT, "%s:%d: duplicate key '%.*s'", lab, l->no, (int)k, l->p);
    if (y->n == cap) {
      size_t nc = cap ? 2 * cap : 16;
      field *nt = hfc_realloc_array(y->top, nc, sizeof *nt);
      if (!nt) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
      y->top = nt;
      cap = nc;
    }
    field *f = &y->top[y->n];
    memset(f, 0, sizeof *f);
    f->key = dup_n(l->p, k);
    if (!f->key) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
    y->n++;
    HFC_FORWARD_IF_ERROR(field_value(ps, l, l->p + k + 1, l->len - k - 1, 0, 0, &f->v));
  }
  return 0;
}

int hfc_cvyaml_parse(const char *buf, size_t n, const char *label, hfc_cvyaml **out) {
  *out = NULL;
  const char *lab = label ? label : "(yaml)";
  HFC_RETURN_ERROR_IF(memchr(buf, '\0', n) != NULL, HFC_EFORMAT, "%s: NUL byte in a text file",
                      lab);
  HFC_RETURN_ERROR_IF(n < 5 || memcmp(buf, "%YAML", 5) != 0, HFC_EFORMAT,
                      "%s: not an OpenCV YAML file (it must start with %%YAML:1.0)", lab);
  hfc_cvyaml *y = NULL;
  parser ps = {lab, NULL, 0, 0};
  int rc = 0;
  HFC_NEW_ZEROED(y, 1);
  if (!y) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", lab);
  y->label = dup_n(lab, strlen(lab));
  if (!y->label) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", lab);
  ps.label = y->label;
  HFC_CHECK_GOTO(rc, split_lines(&ps, buf, n), out);
  HFC_CHECK_GOTO(rc, parse_top(&ps, y), out);
  *out = y;
  y = NULL;
out:
  free(ps.lines);
  hfc_cvyaml_free(y);
  return rc;
}

void hfc_cvyaml_free(hfc_cvyaml *y) {
  if (!y) return;
  for (size_t i = 0; i < y->n; i++) {
    free(y->top[i].key);
    free_value(&y->top[i].v);
  }
  free(y->top);
  free(y->label);
  free(y);
}

static const value *find(const field *f, size_t n, const char *key) {
  for (size_t i = 0; i < n; i++)
    if (strcmp(f[i].key, key) == 0) return &f[i].v;
  return NULL;
}

int hfc_cvyaml_has(const hfc_cvyaml *y, const char *key) {
  const value *v = find(y->top, y->n, key);
  return v && v->kind != V_NULL;
}

/* A plain scalar as a number: 0 finite, 1 non-finite (.inf, .nan and the like), -1 not one. */
static int scalar_number(const scalar *s, double *out) {
  if (s->quoted) return -1;
  const char *t = s->text;
  size_t n = strlen(t);
  const char *u = t + (n > 0 && (t[0] == '+' || t[0] == '-'));
  if (strcmp(u, ".inf") == 0 || strcmp(u, ".Inf") == 0 || strcmp(u, ".INF") == 0 ||
      strcmp(u, ".nan") == 0 || strcmp(u, ".NaN") == 0 || strcmp(u, ".NAN") == 0 ||
      strcmp(u, ".Nan") == 0) {
    *out = NAN;
    return 1;
  }
  if (hfc__parse_double(t, n, out) != 0) return -1;
  return isfinite(*out) ? 0 : 1;
}

static int scalar_int(const scalar *s, int64_t *out) {
  if (s->quoted) return -1;
  if (hfc__parse_int64(s->text, strlen(s->text), out) == 0) return 0;
  double d;
  if (scalar_number(s, &d) != 0 || d != floor(d) || fabs(d) > 9e15) return -1;
  *out = (int64_t)d;
  return 0;
}

int hfc_cvyaml_get_matrix(const hfc_cvyaml *y, const char *key, int max_elems, double *data,
                          int *rows, int *cols) {
  const char *lab = y->label;
  const value *v = find(y->top, y->n, key);
  HFC_RETURN_ERROR_IF(!v || v->kind == V_NULL, HFC_ENOENT, "%s: no key %s", lab, key);
  const value *r = v->kind == V_MAP ? find(v->fields, v->n_fields, "rows") : NULL;
  const value *c = v->kind == V_MAP ? find(v->fields, v->n_fields, "cols") : NULL;
  const value *d = v->kind == V_MAP ? find(v->fields, v->n_fields, "data") : NULL;
  const value *dt = v->kind == V_MAP ? find(v->fields, v->n_fields, "dt") : NULL;
  int64_t nr = 0, nc = 0;
  HFC_RETURN_ERROR_IF(!r || !c || !d || r->kind != V_SCALAR || c->kind != V_SCALAR ||
                          d->kind != V_LIST || scalar_int(&r->s, &nr) != 0 ||
                          scalar_int(&c->s, &nc) != 0,
                      HFC_EFORMAT, "%s: %s is not an opencv-matrix (rows, cols, dt, data)", lab,
                      key);
  if (dt && dt->kind != V_NULL) {
    const char *t = dt->kind == V_SCALAR ? dt->s.text : "?";
    HFC_RETURN_ERROR_IF(strlen(t) != 1 || strchr("ucwsifd", t[0]) == NULL, HFC_EFORMAT,
                        "%s: %s has element type \"%s\" (want a one-channel type such as d)", lab,
                        key, t);
  }
  HFC_RETURN_ERROR_IF(nr < 1 || nc < 1 || nr > max_elems || nc > max_elems || nr * nc > max_elems,
                      HFC_EFORMAT, "%s: %s is %lldx%lld; at most %d elements expected", lab, key,
                      (long long)nr, (long long)nc, max_elems);
  HFC_RETURN_ERROR_IF(d->n_items != (size_t)(nr * nc), HFC_EFORMAT,
                      "%s: %s is %dx%d but has %zu data elements", lab, key, (int)nr, (int)nc,
                      d->n_items);
  for (size_t i = 0; i < d->n_items; i++) {
    double x;
    int k = scalar_number(&d->items[i], &x);
    HFC_RETURN_ERROR_IF(k < 0, HFC_EFORMAT, "%s: %s: element %zu is not a number", lab, key, i);
    HFC_RETURN_ERROR_IF(k > 0, HFC_ERANGE, "%s: %s: element %zu is not a finite number", lab, key,
                        i);
    data[i] = x;
  }
  *rows = (int)nr;
  *cols = (int)nc;
  return 0;
}

int hfc_cvyaml_get_int(const hfc_cvyaml *y, const char *key, int64_t *out) {
  const char *lab = y->label;
  const value *v = find(y->top, y->n, key);
  HFC_RETURN_ERROR_IF(!v || v->kind == V_NULL, HFC_ENOENT, "%s: no key %s", lab, key);
  HFC_RETURN_ERROR_IF(v->kind != V_SCALAR || scalar_int(&v->s, out) != 0, HFC_EFORMAT,
                      "%s: %s is not an integer", lab, key);
  return 0;
}

void hfc_cvyaml_free_strings(char **items, size_t n) {
  if (!items) return;
  for (size_t i = 0; i < n; i++) free(items[i]);
  free(items);
}

int hfc_cvyaml_get_strings(const hfc_cvyaml *y, const char *key, char ***items, size_t *n) {
  *items = NULL;
  *n = 0;
  const char *lab = y->label;
  const value *v = find(y->top, y->n, key);
  HFC_RETURN_ERROR_IF(!v || v->kind == V_NULL, HFC_ENOENT, "%s: no key %s", lab, key);
  HFC_RETURN_ERROR_IF(v->kind != V_LIST, HFC_EFORMAT, "%s: %s is not a list", lab, key);
  char **arr = hfc_calloc_array(v->n_items ? v->n_items : 1, sizeof *arr);
  if (!arr) return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
  for (size_t i = 0; i < v->n_items; i++) {
    const scalar *s = &v->items[i];
    char num[32];
    const char *text = s->text;
    int64_t iv;
    double dv;
    if (!s->quoted && hfc__parse_int64(s->text, strlen(s->text), &iv) == 0 && iv >= -2147483647 - 1 &&
        iv <= 2147483647) {
      snprintf(num, sizeof num, "%lld", (long long)iv);
      text = num;
    } else if (scalar_number(s, &dv) >= 0) {
      hfc_cvyaml_free_strings(arr, i);
      return hfc_error_set(HFC_EFORMAT, "%s: %s: element %zu is not a string", lab, key, i);
    }
    arr[i] = dup_n(text, strlen(text));
    if (!arr[i]) {
      hfc_cvyaml_free_strings(arr, i);
      return hfc_error_set(HFC_ENOMEM, "%s: out of memory", lab);
    }
  }
  *items = arr;
  *n = v->n_items;
  return 0;
}
