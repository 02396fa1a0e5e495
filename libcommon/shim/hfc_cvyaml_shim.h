/* OpenCV FileStorage YAML ("%YAML:1.0", !!opencv-matrix) behind a C interface.
 * The C++ lives in hfc_cvyaml_shim.cc; every OpenCV exception becomes a status with one message
 * naming the label ("calib/intri.yml: YAML parse error at line 3: Incorrect indentation").
 * Only what the camera formats need: top-level keys holding matrices, integers and string
 * lists. Files are read from memory so that the caller controls file access and size. */
#ifndef HFC_CVYAML_SHIM_H
#define HFC_CVYAML_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hfc_cvyaml hfc_cvyaml;               /* a parsed document */
typedef struct hfc_cvyaml_writer hfc_cvyaml_writer; /* a document being written */

/* Parses buf (n bytes; need not be NUL-terminated) as OpenCV YAML. The text must start with
 * "%YAML" (OpenCV cannot read YAML without its header) and the top level must be a map.
 * label names the source in messages and is copied. *out: caller frees with hfc_cvyaml_free. */
int hfc_cvyaml_parse(const char *buf, size_t n, const char *label, hfc_cvyaml **out);
void hfc_cvyaml_free(hfc_cvyaml *y);

/* 1 when the top-level key exists with a non-null value, else 0. */
int hfc_cvyaml_has(const hfc_cvyaml *y, const char *key);

/* Reads an opencv-matrix (a map with rows, cols, dt and data) of at most max_elems elements
 * into data, row-major, as doubles. Elements must be finite. HFC_ENOENT when the key is absent,
 * HFC_EFORMAT when it is not such a matrix; messages name the label and the key. */
int hfc_cvyaml_get_matrix(const hfc_cvyaml *y, const char *key, int max_elems, double *data,
                          int *rows, int *cols);
/* Reads an integer (an integral real is accepted). */
int hfc_cvyaml_get_int(const hfc_cvyaml *y, const char *key, int64_t *out);
/* Reads a sequence of strings (integer elements are turned into their decimal text).
 * *items: caller frees with hfc_cvyaml_free_strings(*items, *n). */
int hfc_cvyaml_get_strings(const hfc_cvyaml *y, const char *key, char ***items, size_t *n);
void hfc_cvyaml_free_strings(char **items, size_t n);

/* A writer into memory. Keys must match [A-Za-z_][A-Za-z0-9_-]* (OpenCV's rule, minus spaces).
 * *out: caller frees with hfc_cvyaml_writer_free, or passes it to hfc_cvyaml_writer_finish. */
int hfc_cvyaml_writer_create(const char *label, hfc_cvyaml_writer **out);
void hfc_cvyaml_writer_free(hfc_cvyaml_writer *w);
/* A rows x cols matrix of doubles (dt: d; OpenCV prints %.16e, so values round-trip). */
int hfc_cvyaml_write_matrix(hfc_cvyaml_writer *w, const char *key, int rows, int cols,
                            const double *data);
/* An integer in the int32 range (OpenCV stores ints as 32-bit). */
int hfc_cvyaml_write_int(hfc_cvyaml_writer *w, const char *key, int64_t v);
int hfc_cvyaml_write_strings(hfc_cvyaml_writer *w, const char *key, const char *const *items,
                             size_t n);
/* Ends the document and returns its text: *buf owned by the caller (free()), NUL-terminated,
 * *n bytes without the NUL. Frees w in every case. */
int hfc_cvyaml_writer_finish(hfc_cvyaml_writer *w, char **buf, size_t *n);

#ifdef __cplusplus
}
#endif

#endif
