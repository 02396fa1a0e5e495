#include "core/hfc_error.h"

#include <stdarg.h>
#include <stdio.h>

static _Thread_local char g_message[2048];
static _Thread_local int g_code;

int hfc_error_set(int code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(g_message, sizeof g_message, fmt, ap);
  va_end(ap);
  g_code = code;
  return code;
}

const char *hfc_error_message(void) { return g_message; }
int hfc_error_code(void) { return g_code; }

void hfc_error_clear(void) {
  g_message[0] = '\0';
  g_code = HFC_OK;
}

const char *hfc_status_str(int code) {
  switch (code) {
    case HFC_OK:
      return "ok";
    case HFC_EINVAL:
      return "invalid argument";
    case HFC_ENOMEM:
      return "out of memory";
    case HFC_EIO:
      return "I/O error";
    case HFC_EFORMAT:
      return "format error";
    case HFC_ENOENT:
      return "no such file";
    case HFC_ERANGE:
      return "value out of range";
    case HFC_EUNSUPPORTED:
      return "unsupported";
    case HFC_EMISMATCH:
      return "mismatch";
    case HFC_EINTERNAL:
      return "internal error";
    default:
      return "unknown error";
  }
}
