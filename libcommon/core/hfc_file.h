/* Whole-file reads: the one place where a format reader turns a path into bytes, so that every
 * reader refuses a missing file, a folder or an oversized file with the same message. */
#ifndef HFC_FILE_H
#define HFC_FILE_H

#include <stddef.h>
#include <stdint.h>

/* For max_bytes when only memory limits the size (meshes). */
#define HFC_FILE_NO_LIMIT SIZE_MAX

/* Reads the whole file at path into *buf (caller frees with free()): *n bytes followed by a NUL
 * that *n does not count, so text parsers may treat the buffer as a string. A file of more than
 * max_bytes is refused: regular files from their size before any reading, pipes and devices once
 * they have delivered max_bytes + 1 bytes. On failure *buf is NULL and *n is 0.
 * Errors, each naming the path:
 *   "x: no such file" (HFC_ENOENT), "x: cannot open: <OS reason>" (HFC_EIO),
 *   "x: cannot stat: <OS reason>" (HFC_EIO), "x: is a folder, not a file" (HFC_EINVAL),
 *   "x: 17825792 bytes, more than the 16 MiB limit" (HFC_ERANGE; "x: more than the 16 MiB limit"
 *   when the size is not known in advance; limits that are not whole MiB read "the 10-byte limit"),
 *   "x: cannot read: <OS reason>" (HFC_EIO), "x: out of memory" (HFC_ENOMEM). */
int hfc_file_read_all(const char *path, size_t max_bytes, uint8_t **buf, size_t *n);

#endif
