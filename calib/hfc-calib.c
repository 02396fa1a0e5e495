/* hfc-calib: studio calibration. One executable, one command per step, dispatched from a table
 * (as git and colmap do), so that every command shares the option conventions and the library. */
#include <stdio.h>
#include <string.h>

#include "calib_cmds.h"
#include "core/hfc_log.h"

typedef struct command {
  const char *name;
  const char *purpose;
  int (*run)(int argc, char **argv);
} command;

static const command COMMANDS[] = {
    {"intrinsics", "K and distortion of one camera from chessboard or ChArUco images",
     hfc_calib_cmd_intrinsics},
    {"extrinsics", "all camera poses from synchronised board views (Ceres bundle adjustment)",
     hfc_calib_cmd_extrinsics},
    {"colmap", "COLMAP structure-from-motion, or triangulation with known poses",
     hfc_calib_cmd_colmap},
    {"convert", "COLMAP text/binary <-> EasyMocap intri/extri.yml <-> nerfstudio transforms.json",
     hfc_calib_cmd_convert},
    {"report", "a PNG with reprojection-error plots and a top view of the cameras",
     hfc_calib_cmd_report},
};
#define N_COMMANDS (sizeof COMMANDS / sizeof COMMANDS[0])

static void usage(FILE *f) {
  fprintf(f,
          "hfc-calib - studio calibration\n\n"
          "usage: hfc-calib COMMAND [options] ...   (hfc-calib COMMAND --help for each)\n\n"
          "commands:\n");
  for (size_t i = 0; i < N_COMMANDS; i++)
    fprintf(f, "  %-11s %s\n", COMMANDS[i].name, COMMANDS[i].purpose);
  fprintf(f,
          "\nexample:\n"
          "  hfc-calib intrinsics --pattern chessboard --cols 9 --rows 6 --square 0.025 \\\n"
          "      --fix-aspect -o calib/cam00 images/cam00/*.png\n");
}

int main(int argc, char **argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "help") == 0) {
    usage(stdout);
    return 0;
  }
  for (size_t i = 0; i < N_COMMANDS; i++)
    if (strcmp(argv[1], COMMANDS[i].name) == 0) {
      char name[64];
      snprintf(name, sizeof name, "hfc-calib %s", COMMANDS[i].name);
      argv[1] = name;
      return COMMANDS[i].run(argc - 1, argv + 1);
    }
  fprintf(stderr, "hfc-calib: unknown command '%s' (hfc-calib --help lists them)\n", argv[1]);
  return 2;
}
