#include "core/hfc_log.h"

#include <stdarg.h>
#include <stdio.h>

static hfc_log_level g_level = HFC_LOG_INFO;
static const char *g_program;

void hfc_log_set_level(hfc_log_level level) { g_level = level; }
hfc_log_level hfc_log_get_level(void) { return g_level; }
void hfc_log_set_program(const char *name) { g_program = name; }
const char *hfc_log_program(void) { return g_program ? g_program : "hifecap"; }

void hfc_log(hfc_log_level level, const char *fmt, ...) {
  if (level > g_level) return;
  /* One fprintf per line: stdio locks the stream per call, so threads do not interleave. */
  char line[2048];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(line, sizeof line, fmt, ap);
  va_end(ap);
  const char *tag = level == HFC_LOG_WARN ? "warning: " : "";
  fprintf(stderr, "%s: %s%s\n", hfc_log_program(), tag, line);
}
