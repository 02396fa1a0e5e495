/* The commands of hfc-calib. Each is a thin main in calib/calib_<command>.c: it gets argv with
 * argv[0] = "hfc-calib <command>", parses its own options with hfc_cli_parse (its hfc_tool's
 * name is "hfc-calib <command>", so messages read "hfc-calib intrinsics: ...") and returns the
 * process exit code (0 ok, 1 run failure, 2 usage error). */
#ifndef HFC_CALIB_CMDS_H
#define HFC_CALIB_CMDS_H

int hfc_calib_cmd_intrinsics(int argc, char **argv);
int hfc_calib_cmd_extrinsics(int argc, char **argv);
int hfc_calib_cmd_colmap(int argc, char **argv);
int hfc_calib_cmd_convert(int argc, char **argv);
int hfc_calib_cmd_report(int argc, char **argv);

#endif
