#include "core/hfc_progress.h"

#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <threads.h>

#include "core/hfc_log.h"

struct hfc_progress {
  char label[64];
  int64_t total;
  _Atomic int64_t done;
  double t_start, t_last_draw;
  int drawn;
  thrd_t owner;
};

static int g_force = -1;

void hfc_progress_force(int mode) { g_force = mode; }

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int enabled(void) {
  if (g_force >= 0) return g_force;
  return hfc_log_get_level() >= HFC_LOG_INFO && isatty(STDERR_FILENO);
}

hfc_progress *hfc_progress_create(const char *label, int64_t total) {
  hfc_progress *p = calloc(1, sizeof *p);
  if (!p) return NULL;
  snprintf(p->label, sizeof p->label, "%s", label ? label : "");
  p->total = total > 0 ? total : 1;
  p->t_start = now_s();
  p->owner = thrd_current();
  return p;
}

static void draw(hfc_progress *p, int final) {
  int64_t done = atomic_load(&p->done);
  if (done > p->total) done = p->total;
  double t = now_s();
  if (!final && (t - p->t_start < 1.0 || t - p->t_last_draw < 0.1)) return;
  if (!enabled()) return;
  p->t_last_draw = t;
  p->drawn = 1;
  const int width = 30;
  int fill = (int)((double)done / (double)p->total * width);
  char bar[64];
  for (int i = 0; i < width; i++) bar[i] = i < fill ? '#' : '.';
  bar[width] = '\0';
  double el = t - p->t_start;
  double eta = done > 0 ? el * (double)(p->total - done) / (double)done : 0.0;
  fprintf(stderr, "\r%s: %s [%s] %lld/%lld %.0fs eta %.0fs\033[K", hfc_log_program(), p->label, bar,
          (long long)done, (long long)p->total, el, eta);
  fflush(stderr);
}

void hfc_progress_update(hfc_progress *p, int64_t done) {
  if (!p) return;
  atomic_store(&p->done, done);
  if (thrd_equal(thrd_current(), p->owner)) draw(p, 0);
}

void hfc_progress_add(hfc_progress *p, int64_t n) {
  if (!p) return;
  atomic_fetch_add(&p->done, n);
  if (thrd_equal(thrd_current(), p->owner)) draw(p, 0);
}

void hfc_progress_free(hfc_progress *p) {
  if (!p) return;
  if (p->drawn) {
    draw(p, 1);
    fputc('\n', stderr);
  }
  free(p);
}
