/* Unit tests of io/hfc_cvyaml: the reader of OpenCV's YAML subset (accepted layouts, values,
 * and one clear message per malformed input). */
#include "hfc_test.h"

#include <math.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_cvyaml.h"

static hfc_cvyaml *parse_ok(const char *text) {
  hfc_cvyaml *y = NULL;
  HFC_ASSERT_OK(hfc_cvyaml_parse(text, strlen(text), "t.yml", &y));
  return y;
}

/* What OpenCV 4.6 writes, with the layouts other writers use (block list at column 0, flow
 * list names, single quotes, comments, CRLF). */
static void test_accepted(void **state) {
  (void)state;
  hfc_cvyaml *y = parse_ok(
      "%YAML:1.0\r\n---\r\n# a comment\r\nnames:\r\n   - \"01\"\r\n   - 'b''c' # trailing\r\n"
      "   - 7\r\nK_01: !!opencv-matrix\r\n   rows: 3\r\n   cols: 3\r\n   dt: d\r\n"
      "   data: [ 1.0000000000000000e+03, 0., 5.1150000000000000e+02, 0.,\r\n"
      "       1.0000000000000000e+03, 3.8350000000000000e+02, 0., 0., 1. ]\r\nH_01: 480\r\n"
      "W_01: 6.4e2\r\nflat:\r\n- x\r\n- \"a\\\"b\\\\c\"\r\nempty:\r\nlist2: [ a, \"b,c\" ]\r\n...\r\n");
  char **s;
  size_t n;
  HFC_ASSERT_OK(hfc_cvyaml_get_strings(y, "names", &s, &n));
  assert_int_equal(n, 3);
  assert_string_equal(s[0], "01");
  assert_string_equal(s[1], "b'c");
  assert_string_equal(s[2], "7");
  hfc_cvyaml_free_strings(s, n);
  HFC_ASSERT_OK(hfc_cvyaml_get_strings(y, "flat", &s, &n));
  assert_int_equal(n, 2);
  assert_string_equal(s[1], "a\"b\\c");
  hfc_cvyaml_free_strings(s, n);
  HFC_ASSERT_OK(hfc_cvyaml_get_strings(y, "list2", &s, &n));
  assert_int_equal(n, 2);
  assert_string_equal(s[1], "b,c");
  hfc_cvyaml_free_strings(s, n);
  double K[9];
  int r, c;
  HFC_ASSERT_OK(hfc_cvyaml_get_matrix(y, "K_01", 9, K, &r, &c));
  assert_int_equal(r, 3);
  assert_int_equal(c, 3);
  HFC_ASSERT_NEAR(K[0], 1000.0, 0);
  HFC_ASSERT_NEAR(K[2], 511.5, 0);
  HFC_ASSERT_NEAR(K[5], 383.5, 0);
  HFC_ASSERT_NEAR(K[8], 1.0, 0);
  int64_t v;
  HFC_ASSERT_OK(hfc_cvyaml_get_int(y, "H_01", &v));
  assert_int_equal(v, 480);
  HFC_ASSERT_OK(hfc_cvyaml_get_int(y, "W_01", &v));
  assert_int_equal(v, 640);
  assert_int_equal(hfc_cvyaml_has(y, "empty"), 0);
  assert_int_equal(hfc_cvyaml_has(y, "names"), 1);
  assert_int_equal(hfc_cvyaml_has(y, "nothing"), 0);
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_int(y, "names", &v), "t.yml: names is not an integer");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_matrix(y, "H_01", 9, K, &r, &c),
                        "t.yml: H_01 is not an opencv-matrix");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_strings(y, "K_01", &s, &n), "t.yml: K_01 is not a list");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_int(y, "nothing", &v), "t.yml: no key nothing");
  hfc_cvyaml_free(y);

  y = parse_ok("%YAML:1.0\nm: !!opencv-matrix\n  rows: 1\n  cols: 2\n  dt: d\n  data: [ .Inf, 1 ]\n"
               "q: !!opencv-matrix\n  rows: 1\n  cols: 1\n  data: [ \"1\" ]\nr: [ 1.5 ]\n");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_matrix(y, "m", 9, K, &r, &c),
                        "t.yml: m: element 0 is not a finite number");
  assert_int_equal(hfc_error_code(), HFC_ERANGE);
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_matrix(y, "q", 9, K, &r, &c),
                        "t.yml: q: element 0 is not a number");
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_get_strings(y, "r", &s, &n), "t.yml: r: element 0 is not a string");
  hfc_cvyaml_free(y);
}

static void test_rejected(void **state) {
  (void)state;
  static const struct {
    const char *text, *needle;
  } cases[] = {
      {"names: []\n", "t.yml: not an OpenCV YAML file"},
      {"%YAML:1.0\na: [ 1, 2\nb: 1\n", "t.yml:2: the list opened here is not closed with ']'"},
      {"%YAML:1.0\na: [ 1, [2] ]\n", "t.yml:2: nested lists are not supported"},
      {"%YAML:1.0\na: [ 1, , 2 ]\n", "t.yml:2: a list item is missing before ','"},
      {"%YAML:1.0\na: [ 1, ]\n", "t.yml:2: a list item is missing before ']'"},
      {"%YAML:1.0\na: [ 1 ] x\n", "t.yml:2: text after the end of a list"},
      {"%YAML:1.0\na: { b: 1 }\n", "t.yml:2: flow maps ('{ }') are not supported"},
      {"%YAML:1.0\na: \"x\n", "t.yml:2: unterminated quoted string"},
      {"%YAML:1.0\na: \"x\\q\"\n", "t.yml:2: unsupported escape"},
      {"%YAML:1.0\na: \"x\" y\n", "t.yml:2: text after a quoted string"},
      {"%YAML:1.0\na: &x 1\n", "t.yml:2: unsupported YAML value starting with '&'"},
      {"%YAML:1.0\na: !!str 1\n", "t.yml:2: unsupported YAML tag"},
      {"%YAML:1.0\na: 1\na: 2\n", "t.yml:3: duplicate key 'a'"},
      {"%YAML:1.0\n\ta: 1\n", "t.yml:2: a tab in the indentation"},
      {"%YAML:1.0\n a: 1\n", "t.yml:2: an indented line where a top-level key"},
      {"%YAML:1.0\na: 1\n%TAG x\n", "t.yml:3: a directive ('%') is only supported on the first line"},
      {"%YAML:1.0\n--- x\n", "t.yml:2: text after a document marker"},
      {"%YAML:1.0\n1a: 1\n", "t.yml:2: expected a top-level key"},
      {"%YAML:1.0\na:b\n", "t.yml:2: expected a top-level key"},
      {"%YAML:1.0\na:\n  - 1\n  - \n", "t.yml:4: a list item needs a value after '- '"},
      {"%YAML:1.0\na:\n  - 1\n   - 2\n", "t.yml:4: unexpected indentation in a list"},
      {"%YAML:1.0\na:\n  - 1\n  b: 2\n", "t.yml:4: expected a list item"},
      {"%YAML:1.0\na:\n  b: 1\n   c: 2\n", "t.yml:4: unexpected indentation"},
      {"%YAML:1.0\na:\n  b: 1\n  b: 2\n", "t.yml:4: duplicate key 'b'"},
      {"%YAML:1.0\na:\n  b:\n    c: 1\n", "t.yml:4: nesting deeper than one map"},
      {"%YAML:1.0\na:\n  - x\n  x\n", "t.yml:4: expected a list item"},
      {"%YAML:1.0\na: !!opencv-matrix\nb: 1\n", "t.yml:2: !!opencv-matrix without its fields"},
      {"%YAML:1.0\na: b: c\n", "t.yml:2: a nested map is not supported here"},
      /* The input that made OpenCV 4.6 spin (fuzz_camyaml timeout, CI of 2026-12-13). */
      {"%YAML:1.0\n---\nnames:AML-,\n... \n  - a_m b-c\xff\xff\xff", "t.yml:3: expected a top-level key"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    hfc_cvyaml *y = (hfc_cvyaml *)1;
    int rc = hfc_cvyaml_parse(cases[i].text, strlen(cases[i].text), "t.yml", &y);
    if (rc >= 0 || y != NULL || !strstr(hfc_error_message(), cases[i].needle)) {
      print_error("case %zu: rc %d, message \"%s\", want \"%s\"\n", i, rc, hfc_error_message(),
                  cases[i].needle);
      fail();
    }
  }
  hfc_cvyaml *y;
  HFC_ASSERT_FAILS_WITH(hfc_cvyaml_parse("%YAML:1.0\0a: 1", 14, "t.yml", &y), "t.yml: NUL byte");
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_accepted), cmocka_unit_test(test_rejected)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
