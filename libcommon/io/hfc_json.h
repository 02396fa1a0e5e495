/* Helpers shared by the JSON readers (cJSON underneath). */
#ifndef HFC_JSON_H
#define HFC_JSON_H

#include <stddef.h>

/* cJSON reports only a position (clamped to the last byte), so "truncated" is told apart from a
 * syntax error by scanning the brackets of s[0..n): 2 when the text ends inside a string, 1
 * inside an open object or array, 0 otherwise (also after an unbalanced closing bracket). */
int hfc_json_ends_inside_value(const char *s, size_t n);

#endif
