/* Private helpers shared by the text-format readers and writers (PLY, OBJ): a C-locale scope
 * for printf/strtod, locale-independent number parsing from a buffer that need not be
 * NUL-terminated, naming the file in out-of-memory messages, and the read-then-parse step
 * of the mesh readers. Not a public header: symbols are hfc__. */
#ifndef HFC_TEXTSCAN_H
#define HFC_TEXTSCAN_H

#include <locale.h>
#include <stddef.h>
#include <stdint.h>

/* While a scope is open, this thread formats and parses numbers in the C locale, whatever
 * setlocale the program did ("%.9g" writes '.', never ','). */
typedef struct hfc__c_locale {
  locale_t c, old;
} hfc__c_locale;
int hfc__c_locale_begin(hfc__c_locale *s);
void hfc__c_locale_end(hfc__c_locale *s);

/* The checked allocator's message does not name the file: when rc is HFC_ENOMEM, re-records
 * it as "<label>: <allocator message>" ("<label>: out of memory" when there is none). Returns
 * rc unchanged either way. */
int hfc__enomem_name_file(int rc, const char *label);

/* Reads the whole file at path (no size limit) and hands it to parse with path as the label:
 * the body of hfc_ply_read and hfc_obj_read. *out as parse leaves it (caller frees with
 * hfc_mesh_free). */
struct hfc_mesh;
typedef int (*hfc__mesh_parse_fn)(const void *buf, size_t n, const char *label,
                                  struct hfc_mesh **out);
int hfc__mesh_read_file(const char *path, hfc__mesh_parse_fn parse, struct hfc_mesh **out);

/* Parses exactly the len bytes at p as a decimal (or strtod-style) number. Returns 0, or -1
 * when the text is not one whole number. "nan" and "inf" parse (callers reject non-finite
 * values where they matter). Exact decimal inputs of up to 15 significant digits take a
 * correctly rounded fast path; the rest go through strtod (inside a C-locale scope). */
int hfc__parse_double(const char *p, size_t len, double *out);
/* Parses exactly len bytes as an optionally signed decimal integer. -1 on junk or overflow. */
int hfc__parse_int64(const char *p, size_t len, int64_t *out);

/* Printable copy of a token for messages: at most 40 bytes, bytes outside printable ASCII as
 * '?', "..." when cut. Returns out (48 bytes). */
const char *hfc__show_token(const char *tok, size_t len, char out[48]);

#endif
