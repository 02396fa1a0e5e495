/* A progress bar on stderr for long work. It draws only when stderr is a terminal, the log
 * level is at least INFO, and the work has already taken a second, so short runs, logs and CI
 * output stay clean. Update it from one thread (the loop's master); it rate-limits itself. */
#ifndef HFC_PROGRESS_H
#define HFC_PROGRESS_H

#include <stdint.h>

typedef struct hfc_progress hfc_progress;

/* label is copied. total > 0. Returns NULL only on allocation failure; every function
 * below accepts NULL and does nothing, so callers need not check. Free with hfc_progress_free. */
hfc_progress *hfc_progress_create(const char *label, int64_t total);
/* done in [0, total]. */
void hfc_progress_update(hfc_progress *p, int64_t done);
/* Adds n to the count; safe from several threads (atomic); draws only from the creating thread. */
void hfc_progress_add(hfc_progress *p, int64_t n);
/* Ends the bar's line (if drawn) and frees. NULL is a no-op. */
void hfc_progress_free(hfc_progress *p);

/* Forces drawing on or off regardless of the terminal test (tests use this). -1 restores auto. */
void hfc_progress_force(int mode);

#endif
