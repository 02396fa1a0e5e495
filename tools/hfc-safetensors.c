/* hfc-safetensors: check a safetensors file, list its tensors (and values), or rewrite it in
 * the reference writer's canonical layout. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "io/hfc_safetensors.h"

static struct cmdline {
  const char *output;
  int values;
} cmd;

static const hfc_opt OPTS[] = {
    {"values", 0, HFC_OPT_FLAG, &cmd.values, NULL, "also print every value (%.17g; integers exactly)",
     NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT",
     "rewrite the file to OUT in canonical layout (sorted, padded header)", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-safetensors",
    "check, list or canonically rewrite a safetensors file",
    "hfc-safetensors [options] IN",
    "Reads IN completely and checks every rule of the format (header length, JSON, dtypes,\n"
    "shapes against offsets, contiguous non-overlapping tensors covering the buffer). Prints\n"
    "one line per metadata pair (\"meta KEY VALUE\") and per tensor in buffer order\n"
    "(\"tensor NAME DTYPE [d0,d1,...]\", with --values followed by \":\" and the values).\n"
    "With -o the same tensors and metadata are written as the reference writer lays them out.",
    "hfc-safetensors --values checkpoint.safetensors",
    OPTS,
    1,
    1};

static int print_values(const hfc_safetensors_file *f, const hfc_st_entry *e) {
  size_t n = (size_t)hfc_safetensors_numel(e->shape, e->n_dims);
  int integer = e->dtype != HFC_ST_F16 && e->dtype != HFC_ST_BF16 && e->dtype != HFC_ST_F32 &&
                e->dtype != HFC_ST_F64;
  if (e->dtype == HFC_ST_F8_E5M2 || e->dtype == HFC_ST_F8_E4M3) return 0; /* no conversion */
  void *buf = hfc_malloc_array(n, 8);
  if (!buf) return HFC_ENOMEM;
  int rc = integer && e->dtype != HFC_ST_U64 ? hfc_safetensors_to_i64(f, e->name, NULL, 0, buf)
                                             : hfc_safetensors_to_f64(f, e->name, NULL, 0, buf);
  if (rc == 0) {
    printf(" :");
    for (size_t i = 0; i < n; i++) {
      if (integer && e->dtype != HFC_ST_U64)
        printf(" %" PRId64, ((int64_t *)buf)[i]);
      else
        printf(" %.17g", ((double *)buf)[i]);
    }
  }
  free(buf);
  return rc;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  hfc_safetensors_file *f = NULL;
  hfc_st_entry *e = NULL;
  hfc_st_meta *m = NULL;
  HFC_CHECK_GOTO(rc, hfc_safetensors_read(argv[argi], &f), out);
  size_t n = hfc_safetensors_count(f), nm = hfc_safetensors_meta_count(f);
  for (size_t i = 0; i < nm; i++)
    printf("meta %s %s\n", hfc_safetensors_meta_at(f, i)->key, hfc_safetensors_meta_at(f, i)->value);
  for (size_t i = 0; i < n; i++) {
    const hfc_st_entry *t = hfc_safetensors_at(f, i);
    printf("tensor %s %s [", t->name, hfc_safetensors_dtype_name(t->dtype));
    for (int d = 0; d < t->n_dims; d++) printf(d ? ",%" PRId64 : "%" PRId64, t->shape[d]);
    printf("]");
    if (cmd.values) HFC_CHECK_GOTO(rc, print_values(f, t), out);
    printf("\n");
  }
  if (cmd.output) {
    HFC_NEW_ARRAY(e, n);
    HFC_NEW_ARRAY(m, nm);
    if (!e || !m) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
    for (size_t i = 0; i < n; i++) e[i] = *hfc_safetensors_at(f, i);
    for (size_t i = 0; i < nm; i++) m[i] = *hfc_safetensors_meta_at(f, i);
    HFC_CHECK_GOTO(rc, hfc_safetensors_write(cmd.output, e, n, m, nm), out);
  }
out:
  free(e);
  free(m);
  hfc_safetensors_free(f);
  if (fflush(stdout) != 0 && rc == 0) rc = hfc_error_set(HFC_EIO, "cannot write to stdout");
  return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
}
