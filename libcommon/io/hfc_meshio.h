/* Mesh files by extension: .ply (io/hfc_ply.h) and .obj (io/hfc_obj.h), case-insensitive.
 * What each format keeps and drops is described in its header; in short, PLY keeps per-vertex
 * normals, colours (with alpha) and uvs plus per-corner texcoords, OBJ keeps groups and the
 * per-corner texcoord / normal streams plus colours without alpha. */
#ifndef HFC_MESHIO_H
#define HFC_MESHIO_H

#include "geom/hfc_mesh.h"

typedef enum hfc_mesh_format {
  HFC_MESH_FORMAT_UNKNOWN = 0,
  HFC_MESH_FORMAT_PLY = 1,
  HFC_MESH_FORMAT_OBJ = 2
} hfc_mesh_format;

typedef struct hfc_mesh_write_opts {
  int ply_ascii; /* PLY: 1 = ascii, 0 = binary_little_endian (default) */
} hfc_mesh_write_opts;

/* Defaults: binary PLY. */
hfc_mesh_write_opts hfc_mesh_write_opts_default(void);

/* Format named by the extension of path. */
hfc_mesh_format hfc_mesh_format_from_path(const char *path);

/* Reads a mesh; HFC_EUNSUPPORTED "x.stl: unknown mesh format (expected .ply or .obj)" for
 * other extensions. *out is owned by the caller: hfc_mesh_free. */
int hfc_mesh_read(const char *path, hfc_mesh **out);

/* Writes m atomically in the format of the extension. opts may be NULL for defaults. */
int hfc_mesh_write(const char *path, const hfc_mesh *m, const hfc_mesh_write_opts *opts);

#endif
