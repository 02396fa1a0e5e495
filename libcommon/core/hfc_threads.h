/* The one threading policy: OpenMP, with the thread count set once from --threads.
 * Parallel loops use static schedules and never reduce floats in thread order, so results are
 * identical for any thread count (determinism is a tool contract). */
#ifndef HFC_THREADS_H
#define HFC_THREADS_H

/* n >= 1 sets the count; n == 0 uses every available core. */
int hfc_threads_set(int n);
/* The count parallel regions will use. */
int hfc_threads_get(void);

#endif
