#include "io/hfc_meshio.h"

#include <strings.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_obj.h"
#include "io/hfc_ply.h"

hfc_mesh_write_opts hfc_mesh_write_opts_default(void) {
  hfc_mesh_write_opts o = {0};
  return o;
}

hfc_mesh_format hfc_mesh_format_from_path(const char *path) {
  const char *slash = strrchr(path, '/');
  const char *dot = strrchr(slash ? slash + 1 : path, '.');
  if (!dot) return HFC_MESH_FORMAT_UNKNOWN;
  if (strcasecmp(dot, ".ply") == 0) return HFC_MESH_FORMAT_PLY;
  if (strcasecmp(dot, ".obj") == 0) return HFC_MESH_FORMAT_OBJ;
  return HFC_MESH_FORMAT_UNKNOWN;
}

int hfc_mesh_read(const char *path, hfc_mesh **out) {
  *out = NULL;
  switch (hfc_mesh_format_from_path(path)) {
    case HFC_MESH_FORMAT_PLY:
      return hfc_ply_read(path, out);
    case HFC_MESH_FORMAT_OBJ:
      return hfc_obj_read(path, out);
    default:
      return hfc_error_set(HFC_EUNSUPPORTED, "%s: unknown mesh format (expected .ply or .obj)",
                           path);
  }
}

int hfc_mesh_write(const char *path, const hfc_mesh *m, const hfc_mesh_write_opts *opts) {
  hfc_mesh_write_opts o = opts ? *opts : hfc_mesh_write_opts_default();
  switch (hfc_mesh_format_from_path(path)) {
    case HFC_MESH_FORMAT_PLY:
      return hfc_ply_write(path, m, o.ply_ascii ? HFC_PLY_ASCII : HFC_PLY_BINARY_LE);
    case HFC_MESH_FORMAT_OBJ:
      return hfc_obj_write(path, m);
    default:
      return hfc_error_set(HFC_EUNSUPPORTED, "%s: unknown mesh format (expected .ply or .obj)",
                           path);
  }
}
