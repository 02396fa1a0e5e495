/* Command-line skeleton shared by every tool (Netpbm/libvips style): one option table drives
 * parsing, validation of numbers and choices, and --help. Every tool gets --help, --version,
 * --quiet, --verbose and --threads for free; tools with randomness declare --seed themselves.
 *
 *   static int threshold = 3;
 *   static const hfc_opt OPTS[] = {
 *     {"threshold", 't', HFC_OPT_INT, &threshold, "N", "minimum area", NULL, 1, 1e9},
 *     {0}};
 *   static const hfc_tool TOOL = {"hfc-x", "does x", "hfc-x [options] IN...", NULL,
 *                                 "hfc-x -t 5 a.png", OPTS, 1, -1};
 *   int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
 *   if (rc) return hfc_cli_exit(&TOOL, rc);
 */
#ifndef HFC_CLI_H
#define HFC_CLI_H

typedef enum hfc_opt_kind {
  HFC_OPT_FLAG,   /* dest: int*, set to 1 */
  HFC_OPT_INT,    /* dest: int*, range [min, max] when min < max */
  HFC_OPT_DOUBLE, /* dest: double*, finite, range [min, max] when min < max */
  HFC_OPT_STRING, /* dest: const char** (borrowed from argv) */
  HFC_OPT_CHOICE  /* dest: int*, index into choices "a|b|c" */
} hfc_opt_kind;

typedef struct hfc_opt {
  const char *name; /* long name without "--"; NULL ends the table */
  char short_name;  /* 0 for none */
  hfc_opt_kind kind;
  void *dest;          /* borrowed; written by hfc_cli_parse */
  const char *metavar; /* "N", "FILE"... shown in --help */
  const char *help;    /* one line; the default is appended by the tool's text */
  const char *choices; /* for HFC_OPT_CHOICE */
  double min, max;
} hfc_opt;

typedef struct hfc_tool {
  const char *name;        /* "hfc-key" */
  const char *purpose;     /* one line */
  const char *usage;       /* "hfc-key [options] IN -o OUT" */
  const char *description; /* paragraphs for --help, may be NULL */
  const char *example;     /* at least one runnable example */
  const hfc_opt *opts;
  int min_args, max_args; /* positional argument count; max_args < 0: unlimited */
} hfc_tool;

/* Parses argv. On return *argi is the index of the first positional argument (positionals are
 * permuted to the end, as GNU getopt does). Returns 0 to run, 1 when --help or --version was
 * handled (exit 0), or a negative status for a usage error (message recorded). Also sets the
 * log program name and level, the thread count and the signal cleanup of atomic files. */
int hfc_cli_parse(const hfc_tool *tool, int argc, char **argv, int *argi);

/* Exit code for a parse result: 0 for rc > 0; for rc < 0 prints "<tool>: <message>" and
 * returns 2 (usage error). */
int hfc_cli_exit(const hfc_tool *tool, int rc);

/* For a failed run: prints "<tool>: <message>" (the recorded error) and returns 1. */
int hfc_cli_fail(const hfc_tool *tool);

/* Runs fn(ctx, i) for every i in [0, n): in parallel over items (OpenMP, dynamic schedule; a
 * single item runs alone and keeps the threads for its own loops), with a progress bar labelled
 * `what` (shown only on a terminal, after a second). fn returns a status and records its message
 * as usual. The first failure in item order is printed as "<tool>: <message>", and items after
 * it are not started, so one bad input (or an unwritable folder) gives one line, not one per
 * item; items before it still finish, which makes the reported item independent of scheduling.
 * Outputs of items that succeeded are complete files. Returns the exit code: 0 or 1. */
int hfc_cli_run_batch(const hfc_tool *tool, const char *what, int n, int (*fn)(void *ctx, int i),
                      void *ctx);

/* Prints the --help text to stdout. */
void hfc_cli_print_help(const hfc_tool *tool);

#endif
