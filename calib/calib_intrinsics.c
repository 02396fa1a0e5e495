/* PLACEHOLDER until the intrinsics command lands (this session): refuses to run. */
#include <stdio.h>

#include "calib_cmds.h"

int hfc_calib_cmd_intrinsics(int argc, char **argv) {
  (void)argc;
  fprintf(stderr, "%s: not built yet\n", argv[0]);
  return 1;
}
