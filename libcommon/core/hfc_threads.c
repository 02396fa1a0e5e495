#include "core/hfc_threads.h"

#include <omp.h>

#include "core/hfc_error.h"

static int g_threads;

int hfc_threads_set(int n) {
  HFC_RETURN_ERROR_IF(n < 0 || n > 4096, HFC_EINVAL, "--threads: %d is not in [0, 4096]", n);
  g_threads = n == 0 ? omp_get_num_procs() : n;
  omp_set_num_threads(g_threads);
  return HFC_OK;
}

int hfc_threads_get(void) { return g_threads > 0 ? g_threads : omp_get_max_threads(); }
