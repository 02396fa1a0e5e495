#include "core/hfc_cli.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_progress.h"
#include "core/hfc_threads.h"

#define HFC_VERSION "0.1.0"
#define MAX_OPTS 96

enum { ID_HELP = 1000, ID_VERSION, ID_QUIET, ID_VERBOSE, ID_THREADS, ID_USER };

static int choice_index(const char *choices, const char *value) {
  size_t vl = strlen(value);
  int idx = 0;
  for (const char *p = choices; *p; idx++) {
    const char *bar = strchr(p, '|');
    size_t len = bar ? (size_t)(bar - p) : strlen(p);
    if (len == vl && strncmp(p, value, len) == 0) return idx;
    if (!bar) break;
    p = bar + 1;
  }
  return -1;
}

static int set_value(const hfc_opt *o, const char *arg) {
  char *end = NULL;
  switch (o->kind) {
    case HFC_OPT_FLAG:
      *(int *)o->dest = 1;
      return HFC_OK;
    case HFC_OPT_INT: {
      long v = strtol(arg, &end, 10);
      HFC_RETURN_ERROR_IF(!*arg || *end, HFC_EINVAL, "--%s: \"%s\" is not an integer", o->name,
                          arg);
      HFC_RETURN_ERROR_IF(o->min < o->max && (v < o->min || v > o->max), HFC_EINVAL,
                          "--%s: %ld is not in [%g, %g]", o->name, v, o->min, o->max);
      *(int *)o->dest = (int)v;
      return HFC_OK;
    }
    case HFC_OPT_DOUBLE: {
      double v = strtod(arg, &end);
      HFC_RETURN_ERROR_IF(!*arg || *end || !isfinite(v), HFC_EINVAL,
                          "--%s: \"%s\" is not a finite number", o->name, arg);
      HFC_RETURN_ERROR_IF(o->min < o->max && (v < o->min || v > o->max), HFC_EINVAL,
                          "--%s: %g is not in [%g, %g]", o->name, v, o->min, o->max);
      *(double *)o->dest = v;
      return HFC_OK;
    }
    case HFC_OPT_STRING:
      *(const char **)o->dest = arg;
      return HFC_OK;
    case HFC_OPT_CHOICE: {
      int idx = choice_index(o->choices, arg);
      HFC_RETURN_ERROR_IF(idx < 0, HFC_EINVAL, "--%s: \"%s\" is not one of %s", o->name, arg,
                          o->choices);
      *(int *)o->dest = idx;
      return HFC_OK;
    }
  }
  return hfc_error_set(HFC_EINTERNAL, "--%s: unknown option kind", o->name);
}

void hfc_cli_print_help(const hfc_tool *t) {
  printf("%s: %s\n\nUsage: %s\n", t->name, t->purpose, t->usage);
  if (t->description) printf("\n%s\n", t->description);
  printf("\nOptions:\n");
  for (const hfc_opt *o = t->opts; o && o->name; o++) {
    char left[64];
    const char *mv = o->kind == HFC_OPT_FLAG ? "" : (o->metavar ? o->metavar : "VALUE");
    if (o->short_name)
      snprintf(left, sizeof left, "-%c, --%s%s%s", o->short_name, o->name, *mv ? " " : "", mv);
    else
      snprintf(left, sizeof left, "    --%s%s%s", o->name, *mv ? " " : "", mv);
    printf("  %-28s %s", left, o->help ? o->help : "");
    if (o->kind == HFC_OPT_CHOICE) printf(" (%s)", o->choices);
    printf("\n");
  }
  printf("  %-28s %s\n", "    --threads N", "worker threads (0 = all cores; default 0)");
  printf("  %-28s %s\n", "-q, --quiet", "print errors only");
  printf("  %-28s %s\n", "-v, --verbose", "print debugging detail");
  printf("  %-28s %s\n", "    --version", "print the version and exit");
  printf("  %-28s %s\n", "-h, --help", "print this help and exit");
  printf("\nExample:\n  %s\n", t->example);
  printf("\nExit status: 0 on success, 1 on a failed run, 2 on a usage error.\n");
}

int hfc_cli_parse(const hfc_tool *t, int argc, char **argv, int *argi) {
  hfc_log_set_program(t->name);
  hfc_atomic_install_signal_cleanup();
  struct option lo[MAX_OPTS + 8];
  char shorts[2 * MAX_OPTS + 8];
  int n = 0, ns = 0;
  shorts[ns++] = ':'; /* report a missing argument distinctly */
  for (const hfc_opt *o = t->opts; o && o->name; o++, n++) {
    HFC_RETURN_ERROR_IF(n >= MAX_OPTS, HFC_EINTERNAL, "too many options");
    lo[n] = (struct option){o->name, o->kind == HFC_OPT_FLAG ? no_argument : required_argument,
                            NULL, ID_USER + n};
    if (o->short_name) {
      shorts[ns++] = o->short_name;
      if (o->kind != HFC_OPT_FLAG) shorts[ns++] = ':';
    }
  }
  lo[n++] = (struct option){"help", no_argument, NULL, ID_HELP};
  lo[n++] = (struct option){"version", no_argument, NULL, ID_VERSION};
  lo[n++] = (struct option){"quiet", no_argument, NULL, ID_QUIET};
  lo[n++] = (struct option){"verbose", no_argument, NULL, ID_VERBOSE};
  lo[n++] = (struct option){"threads", required_argument, NULL, ID_THREADS};
  lo[n] = (struct option){0, 0, 0, 0};
  memcpy(shorts + ns, "hqv", 4);

  int threads = 0;
  opterr = 0;
  optind = 1;
  for (;;) {
    int li = -1;
    int c = getopt_long(argc, argv, shorts, lo, &li);
    if (c == -1) break;
    if (c == '?') {
      if (optopt && optopt < 256)
        return hfc_error_set(HFC_EINVAL, "unknown option -%c (see --help)", optopt);
      return hfc_error_set(HFC_EINVAL, "unknown option %s (see --help)", argv[optind - 1]);
    }
    if (c == ':') return hfc_error_set(HFC_EINVAL, "option %s needs a value", argv[optind - 1]);
    if (c == 'h' || c == ID_HELP) {
      hfc_cli_print_help(t);
      return 1;
    }
    if (c == ID_VERSION) {
      printf("%s (hifecap) %s\n", t->name, HFC_VERSION);
      return 1;
    }
    if (c == 'q' || c == ID_QUIET) {
      hfc_log_set_level(HFC_LOG_ERROR);
      continue;
    }
    if (c == 'v' || c == ID_VERBOSE) {
      hfc_log_set_level(HFC_LOG_DEBUG);
      continue;
    }
    if (c == ID_THREADS) {
      char *end;
      long v = strtol(optarg, &end, 10);
      HFC_RETURN_ERROR_IF(!*optarg || *end || v < 0 || v > 4096, HFC_EINVAL,
                          "--threads: \"%s\" is not an integer in [0, 4096]", optarg);
      threads = (int)v;
      continue;
    }
    const hfc_opt *o = NULL;
    if (c >= ID_USER) {
      o = &t->opts[c - ID_USER];
    } else {
      for (const hfc_opt *p = t->opts; p && p->name; p++)
        if (p->short_name == c) o = p;
    }
    HFC_RETURN_ERROR_IF(!o, HFC_EINTERNAL, "option table mismatch");
    HFC_FORWARD_IF_ERROR(set_value(o, optarg));
  }
  HFC_FORWARD_IF_ERROR(hfc_threads_set(threads));
  int npos = argc - optind;
  HFC_RETURN_ERROR_IF(npos < t->min_args, HFC_EINVAL,
                      "expected %s%d argument%s, got %d (see --help)",
                      t->max_args == t->min_args ? "" : "at least ", t->min_args,
                      t->min_args == 1 ? "" : "s", npos);
  HFC_RETURN_ERROR_IF(t->max_args >= 0 && npos > t->max_args, HFC_EINVAL,
                      "expected at most %d argument%s, got %d (see --help)", t->max_args,
                      t->max_args == 1 ? "" : "s", npos);
  *argi = optind;
  return HFC_OK;
}

int hfc_cli_exit(const hfc_tool *t, int rc) {
  if (rc > 0) return 0;
  fprintf(stderr, "%s: %s\n", t->name, hfc_error_message());
  return 2;
}

int hfc_cli_fail(const hfc_tool *t) {
  const char *m = hfc_error_message();
  fprintf(stderr, "%s: %s\n", t->name, *m ? m : "failed (no message recorded: a bug)");
  return 1;
}

int hfc_cli_run_batch(const hfc_tool *t, const char *what, int n, int (*fn)(void *ctx, int i),
                      void *ctx) {
  if (n <= 0) return 0;
  int first_bad = n;
  char msg[1024] = "";
  hfc_progress *pg = hfc_progress_create(what, n);
#pragma omp parallel for schedule(dynamic, 1) if (n > 1)
  for (int i = 0; i < n; i++) {
    int bad;
#pragma omp atomic read
    bad = first_bad;
    if (i > bad) continue;
    if (fn(ctx, i) < 0) {
#pragma omp critical(hfc_cli_batch_first_bad)
      if (i < first_bad) {
        snprintf(msg, sizeof msg, "%s", hfc_error_message());
#pragma omp atomic write
        first_bad = i;
      }
    }
    hfc_progress_add(pg, 1);
  }
  hfc_progress_free(pg);
  if (first_bad == n) return 0;
  fprintf(stderr, "%s: %s\n", t->name, *msg ? msg : "failed (no message recorded: a bug)");
  return 1;
}
