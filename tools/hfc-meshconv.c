/* hfc-meshconv: convert meshes and point clouds between PLY (ascii / binary) and OBJ. */
#include <stdio.h>
#include <string.h>

#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_meshio.h"

static struct cmdline {
  const char *output;
  const char *group;
  int ascii;
  int triangulate;
} cmd;

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT", "output mesh (.ply or .obj); required",
     NULL, 0, 0},
    {"ascii", 0, HFC_OPT_FLAG, &cmd.ascii, NULL,
     "write PLY as ascii (default: binary little endian)", NULL, 0, 0},
    {"group", 'g', HFC_OPT_STRING, &cmd.group, "NAME",
     "keep only the faces of this OBJ group (vertices compacted, order kept)", NULL, 0, 0},
    {"triangulate", 0, HFC_OPT_FLAG, &cmd.triangulate, NULL, "split polygons into triangle fans",
     NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-meshconv",
    "convert meshes and point clouds between PLY and OBJ",
    "hfc-meshconv [options] IN -o OUT",
    "Reads IN (.ply ascii/binary either byte order, or .obj with groups) and writes OUT in the\n"
    "format of its extension. The input is validated completely first (counts, indices,\n"
    "finite values), so a bad file never produces an output. What each format cannot hold is\n"
    "dropped: PLY has no groups, OBJ has no alpha.",
    "hfc-meshconv --group body makehuman/mesh/base.obj -o body.ply",
    OPTS,
    1,
    1};

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cmd.output) {
    hfc_error_set(HFC_EINVAL, "no output given (-o OUT)");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  if (hfc_mesh_format_from_path(cmd.output) == HFC_MESH_FORMAT_UNKNOWN) {
    hfc_error_set(HFC_EINVAL, "%s: unknown mesh format (expected .ply or .obj)", cmd.output);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  const char *in = argv[argi];
  hfc_mesh *m = NULL, *tmp = NULL;
  HFC_CHECK_GOTO(rc, hfc_mesh_read(in, &m), out);
  if (cmd.group) {
    HFC_CHECK_GOTO(rc, hfc_mesh_extract_group(m, cmd.group, &tmp, NULL), out);
    hfc_mesh_free(m);
    m = tmp;
    tmp = NULL;
  }
  if (cmd.triangulate) {
    HFC_CHECK_GOTO(rc, hfc_mesh_triangulate(m, &tmp), out);
    hfc_mesh_free(m);
    m = tmp;
    tmp = NULL;
  }
  hfc_mesh_write_opts wo = hfc_mesh_write_opts_default();
  wo.ply_ascii = cmd.ascii;
  HFC_CHECK_GOTO(rc, hfc_mesh_write(cmd.output, m, &wo), out);
  hfc_info("%s: %zu vertices, %zu faces, %zu groups", cmd.output, m->n_vertices, m->n_faces,
           m->n_groups);
out:
  hfc_mesh_free(m);
  hfc_mesh_free(tmp);
  return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
}
