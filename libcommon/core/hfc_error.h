/* Error status and the one-message-per-error rule.
 *
 * Library functions return int: 0 (HFC_OK) on success, a negative hfc_status on failure. The
 * function that *detects* a failure records one message with hfc_error_set(); callers only
 * propagate the status (HFC_FORWARD_IF_ERROR). Messages name the file and the problem,
 * "images/cam03/000012.png: not a PNG file", so that a tool's main can print
 * "hfc-key: <message>" and nothing more. The buffer is thread-local. */
#ifndef HFC_ERROR_H
#define HFC_ERROR_H

#include <stddef.h>

typedef enum hfc_status {
  HFC_OK = 0,
  HFC_EINVAL = -1,       /* bad argument or option value */
  HFC_ENOMEM = -2,       /* allocation failed or a size overflowed */
  HFC_EIO = -3,          /* the OS failed to read, write, rename... */
  HFC_EFORMAT = -4,      /* a file is corrupt, truncated or not the format it claims */
  HFC_ENOENT = -5,       /* a named input does not exist */
  HFC_ERANGE = -6,       /* a value is out of its allowed range (index, size, NaN) */
  HFC_EUNSUPPORTED = -7, /* valid but not supported by this build or this function */
  HFC_EMISMATCH = -8,    /* inputs that must agree (sizes, counts) do not */
  HFC_EINTERNAL = -9     /* a bug or an exception escaped a dependency */
} hfc_status;

/* Records the message for the current thread (printf-style) and returns code, so that
 * `return hfc_error_set(HFC_EFORMAT, "%s: truncated", path);` is the whole idiom.
 * A later call overwrites the message: only the detecting function should call this. */
int hfc_error_set(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Borrowed; valid until the next hfc_error_set/clear on this thread. "" when none. */
const char *hfc_error_message(void);
/* Code of the last recorded error on this thread, HFC_OK when none. */
int hfc_error_code(void);
void hfc_error_clear(void);
/* Short constant name of a status ("format error"). Never NULL. */
const char *hfc_status_str(int code);

#define HFC_RETURN_ERROR_IF(cond, code, ...)             \
  do {                                                   \
    if (cond) return hfc_error_set((code), __VA_ARGS__); \
  } while (0)
#define HFC_FORWARD_IF_ERROR(expr)     \
  do {                                 \
    int hfc__rc_ = (expr);             \
    if (hfc__rc_ < 0) return hfc__rc_; \
  } while (0)
/* For functions with one cleanup exit: assign the status to rc and jump on failure. */
#define HFC_CHECK_GOTO(rc, expr, label) \
  do {                                  \
    (rc) = (expr);                      \
    if ((rc) < 0) goto label;           \
  } while (0)
#define HFC_FAIL_GOTO(rc, label, code, ...)    \
  do {                                         \
    (rc) = hfc_error_set((code), __VA_ARGS__); \
    goto label;                                \
  } while (0)

#endif
