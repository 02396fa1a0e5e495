/* Helpers shared by the JSON readers (hfc_json.h). */
#include "io/hfc_json.h"

int hfc_json_ends_inside_value(const char *s, size_t n) {
  int depth = 0, in_str = 0, esc = 0;
  for (size_t i = 0; i < n; i++) {
    char c = s[i];
    if (in_str) {
      if (esc)
        esc = 0;
      else if (c == '\\')
        esc = 1;
      else if (c == '"')
        in_str = 0;
      continue;
    }
    if (c == '"')
      in_str = 1;
    else if (c == '{' || c == '[')
      depth++;
    else if ((c == '}' || c == ']') && --depth < 0)
      return 0;
  }
  return in_str ? 2 : depth > 0;
}
