/* Path templates such as "images/cam%02d/%06d.png".
 *
 * Only integer fields are allowed: %d, %Nd and %0Nd (N up to 20), and %% for a literal percent.
 * Anything else (%s, %n, %x, a '*' width...) is rejected, so a template from a config file can
 * never read or write memory the way a printf format could. */
#ifndef HFC_PATH_H
#define HFC_PATH_H

#include <stddef.h>
#include <stdint.h>

/* Number of integer fields in tmpl, or a negative status (message names the template). */
int hfc_path_template_fields(const char *tmpl);

/* Formats tmpl with exactly n_args integers into buf (capacity cap, always NUL-terminated on
 * success). Fails with HFC_EINVAL on a bad template or a wrong argument count, and with
 * HFC_ERANGE when the result does not fit. */
int hfc_path_format(char *buf, size_t cap, const char *tmpl, const int64_t *args, int n_args);

/* Creates every missing folder of `dir` (like mkdir -p). */
int hfc_path_mkdirs(const char *dir);
/* Creates the folders above the file `path`. */
int hfc_path_mkdirs_for(const char *path);
/* Borrowed pointer to the last component of path. */
const char *hfc_path_basename(const char *path);
/* Joins dir and name with one '/', into buf. HFC_ERANGE when it does not fit. */
int hfc_path_join(char *buf, size_t cap, const char *dir, const char *name);
/* Replaces the extension of the file name in path (".png" -> ".exr"); adds one if none. */
int hfc_path_replace_ext(char *buf, size_t cap, const char *path, const char *new_ext);
/* Batch tools write OUTDIR/<output name of input i>, where the output name is the input's
 * base name with its extension replaced by new_ext (kept as it is when new_ext is NULL). Finds
 * two inputs that would write the same file: returns 1 and sets *later to the smallest index
 * whose name repeats that of an earlier input and *earlier to the first such input; returns 0
 * when every name is distinct, or a negative status. O(n log n), so a batch of 100,000 frames
 * starts at once. The caller words the usage error. */
int hfc_path_find_output_collision(char *const *inputs, int n, const char *new_ext, int *later,
                                   int *earlier);

/* 1 if path exists (any type), else 0. */
int hfc_path_exists(const char *path);

#endif
