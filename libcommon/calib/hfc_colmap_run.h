/* Running the COLMAP command-line program.
 *
 * The program is $HFC_COLMAP when set (a path or a name looked up in PATH), else "colmap" from
 * PATH. It is started with posix_spawnp and an argument vector, never through a shell, so image
 * folders with spaces or shell characters in their names are passed as they are. Its stdout and
 * stderr go to a log file (appended, so that the steps of one run share one log); a non-zero
 * exit status or a death by signal is an error whose message carries the last error line of
 * that step's output and names the log:
 *   "colmap mapper failed (exit 1): Check failed: ... (log: out/colmap-work/colmap.log)" */
#ifndef HFC_COLMAP_RUN_H
#define HFC_COLMAP_RUN_H

#include <stddef.h>

/* The program that hfc_colmap_exec starts: $HFC_COLMAP or "colmap". Borrowed. */
const char *hfc_colmap_program(void);

/* Runs `colmap args[0] args[1] ...` (args ends with NULL; args[0] is the COLMAP command, such
 * as "feature_extractor") with stdout and stderr appended to log_path (created when missing).
 * Returns 0 when the program exits with status 0. Errors: HFC_ENOENT when the program cannot be
 * started, HFC_EIO when the log cannot be opened, HFC_EINTERNAL for a failed run (message as
 * above). */
int hfc_colmap_exec(const char *const *args, const char *log_path);

/* Runs `colmap args...` and returns its stdout and stderr together in *out (NUL-terminated,
 * caller frees with free()), at most max_bytes of it (the rest is read and dropped). The exit
 * status is not checked: `colmap -h` exits 0, but some builds exit 1 for help texts. Errors:
 * HFC_ENOENT when the program cannot be started. */
int hfc_colmap_capture(const char *const *args, size_t max_bytes, char **out);

/* COLMAP's version ("3.8") and whether it was built with CUDA, from the banner of `colmap -h`
 * ("COLMAP 3.8 (Commit ... with CUDA)" or "... without CUDA"). version may be NULL. Errors:
 * HFC_ENOENT when the program cannot be started, HFC_EFORMAT when the banner is not COLMAP's. */
int hfc_colmap_version(char *version, size_t cap, int *has_cuda);

/* The last line of text that reads as an error ("ERROR", "error", "Check failed", "Failed",
 * "F1213 ..." glog fatals), else the last non-empty line, copied into line (cap bytes,
 * truncated). "" when text has none. */
void hfc_colmap_last_error_line(const char *text, char *line, size_t cap);

#endif
