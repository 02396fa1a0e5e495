/* Writing OpenCV FileStorage YAML ("%YAML:1.0", !!opencv-matrix) behind a C interface, so that
 * the files are byte for byte what OpenCV writes. The C++ lives in hfc_cvyaml_shim.cc; every
 * OpenCV exception becomes a status with one message naming the label. Only what the camera
 * formats need: top-level keys holding matrices, integers and string lists, into memory.
 * Reading is io/hfc_cvyaml.h (our own parser of the same subset). */
#ifndef HFC_CVYAML_SHIM_H
#define HFC_CVYAML_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hfc_cvyaml_writer hfc_cvyaml_writer; /* a document being written */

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
