/* Reading OpenCV FileStorage YAML ("%YAML:1.0", !!opencv-matrix): the subset that OpenCV and
 * EasyMocap write for camera files. Writing stays with OpenCV (shim/hfc_cvyaml_shim.h).
 *
 * Why our own reader: OpenCV 4.6's YAML parser loops forever on some malformed files (found by
 * tests/fuzz/fuzz_camyaml.c; a layout pre-check only moved the hangs around), and a camera file
 * is user input. The subset (docs/formats.md, "EasyMocap camera files"):
 *   - line 1 starts with "%YAML"; "---" and "..." lines (alone, or with a comment) are document
 *     markers; '#' starts a comment outside quotes; tabs may not indent;
 *   - the top level is a map: "key: value" at column 0, key [A-Za-z_][A-Za-z0-9_-]*, unique;
 *   - a value is a scalar (plain, "double-quoted" with \" \\ \/ \n \t escapes, or 'single-quoted'
 *     with ''), a flow list "[ a, b ]" (may span lines), a block list ("- item" lines, indented
 *     or at column 0), or a map one level deep ("!!opencv-matrix" or no tag, then indented
 *     "key: scalar-or-flow-list" lines), or nothing (null);
 *   - nothing else (anchors, flow maps, nested lists, multi-line strings) is accepted.
 * Numbers are read in the C locale. Every error names the label and the line. */
#ifndef HFC_CVYAML_H
#define HFC_CVYAML_H

#include <stddef.h>
#include <stdint.h>

typedef struct hfc_cvyaml hfc_cvyaml; /* a parsed document; opaque */

/* Parses buf (n bytes; need not be NUL-terminated). label names the source in messages and is
 * copied. *out: caller frees with hfc_cvyaml_free. */
int hfc_cvyaml_parse(const char *buf, size_t n, const char *label, hfc_cvyaml **out);
void hfc_cvyaml_free(hfc_cvyaml *y);

/* 1 when the top-level key exists with a non-null value, else 0. */
int hfc_cvyaml_has(const hfc_cvyaml *y, const char *key);

/* Reads an opencv-matrix (a map with integer rows and cols, optional one-channel dt, and a data
 * list of rows * cols numbers) of at most max_elems elements into data, row-major. Elements must
 * be finite. HFC_ENOENT when the key is absent, HFC_EFORMAT when it is not such a matrix,
 * HFC_ERANGE for a non-finite element; messages name the label and the key. */
int hfc_cvyaml_get_matrix(const hfc_cvyaml *y, const char *key, int max_elems, double *data,
                          int *rows, int *cols);
/* Reads an integer (an integral real of magnitude <= 9e15 is accepted; quoted text is not). */
int hfc_cvyaml_get_int(const hfc_cvyaml *y, const char *key, int64_t *out);
/* Reads a list of strings. As OpenCV does, an unquoted integer element becomes its decimal text
 * ("- 01" -> "1"); an unquoted real is refused. *items: caller frees with
 * hfc_cvyaml_free_strings(*items, *n). */
int hfc_cvyaml_get_strings(const hfc_cvyaml *y, const char *key, char ***items, size_t *n);
void hfc_cvyaml_free_strings(char **items, size_t n);

#endif
