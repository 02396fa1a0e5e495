/* Levelled logging to stderr. Tools set the level from --quiet/--verbose; the library logs
 * warnings and progress information but never errors (errors travel as statuses). */
#ifndef HFC_LOG_H
#define HFC_LOG_H

typedef enum hfc_log_level {
  HFC_LOG_ERROR = 0, /* --quiet: only the final error line of a tool */
  HFC_LOG_WARN = 1,
  HFC_LOG_INFO = 2, /* default */
  HFC_LOG_DEBUG = 3 /* --verbose */
} hfc_log_level;

void hfc_log_set_level(hfc_log_level level);
hfc_log_level hfc_log_get_level(void);
/* Prefix of every line ("hfc-key"); borrowed, must outlive all logging. NULL for none. */
void hfc_log_set_program(const char *name);
const char *hfc_log_program(void);

/* Writes "<program>: <message>\n" to stderr when level <= the current level.
 * Lines from several threads never interleave within a line. */
void hfc_log(hfc_log_level level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#define hfc_warn(...) hfc_log(HFC_LOG_WARN, __VA_ARGS__)
#define hfc_info(...) hfc_log(HFC_LOG_INFO, __VA_ARGS__)
#define hfc_debug(...) hfc_log(HFC_LOG_DEBUG, __VA_ARGS__)

#endif
