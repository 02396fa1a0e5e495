/* PLACEHOLDER until the extrinsics command lands (this session): refuses to run. */
#include <stdio.h>

#include "calib_cmds.h"

int hfc_calib_cmd_extrinsics(int argc, char **argv) {
  (void)argc;
  fprintf(stderr, "%s: not built yet\n", argv[0]);
  return 1;
}
