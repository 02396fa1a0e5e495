/* Atomic output files: write to a temp file in the destination's folder, fsync, rename.
 * A reader (make, another stage) sees either the old file or the complete new one, never a
 * half-written one, and a failed or interrupted writer leaves the old file untouched.
 *
 *   hfc_atomic_file *f;
 *   HFC_FORWARD_IF_ERROR(hfc_atomic_open("out/mask.png", &f));
 *   ... write to hfc_atomic_fp(f) ...
 *   return hfc_atomic_commit(f);      // or hfc_atomic_abort(f) on any failure
 *
 * The temp file is ".<name>.tmp-XXXXXX<.ext>" beside the destination: same file system (so
 * rename is atomic), and the extension is kept for writers that choose a format by name.
 * SIGINT/SIGTERM/SIGHUP remove pending temp files once hfc_atomic_install_signal_cleanup ran. */
#ifndef HFC_ATOMIC_H
#define HFC_ATOMIC_H

#include <stdio.h>

typedef struct hfc_atomic_file hfc_atomic_file;

/* Creates the temp file and opens it for binary writing. *out is owned by the caller and is
 * released by exactly one of hfc_atomic_commit / hfc_atomic_abort. Errors name `path`. */
int hfc_atomic_open(const char *path, hfc_atomic_file **out);
/* Borrowed stream, valid until commit/abort. NULL after hfc_atomic_close_stream. */
FILE *hfc_atomic_fp(hfc_atomic_file *f);
/* Borrowed temp path, for writers that open files by name (OpenImageIO, OpenCV). */
const char *hfc_atomic_tmp_path(const hfc_atomic_file *f);
/* Closes our stream so that another writer can write the temp path. */
int hfc_atomic_close_stream(hfc_atomic_file *f);
/* Flushes, fsyncs, renames over the destination and fsyncs the folder. Frees f, also on
 * failure, in which case the temp file is removed and the destination is untouched. */
int hfc_atomic_commit(hfc_atomic_file *f);
/* Removes the temp file and frees f. NULL is a no-op. */
void hfc_atomic_abort(hfc_atomic_file *f);

/* Writes a whole buffer atomically. */
int hfc_atomic_write_buffer(const char *path, const void *data, size_t n);

/* Installs SIGINT/SIGTERM/SIGHUP handlers that unlink pending temp files and then die by the
 * same signal. Tools call it once (hfc_cli_parse does). */
void hfc_atomic_install_signal_cleanup(void);

#endif
