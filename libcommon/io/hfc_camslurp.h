/* Private to libcommon/io: whole-file reads for the camera formats (COLMAP, YAML). */
#ifndef HFC_CAMSLURP_H
#define HFC_CAMSLURP_H

#include <stddef.h>

/* Reads path into *buf (caller frees with free(); NUL-terminated, *n excludes the NUL).
 * Errors name the path: "x/cameras.txt: no such file", "...: is a folder", "...: larger than
 * N bytes". */
int hfc__camslurp_read(const char *path, size_t max_bytes, char **buf, size_t *n);

#endif
