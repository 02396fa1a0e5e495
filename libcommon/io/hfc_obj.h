/* Wavefront OBJ meshes, read and written.
 *
 * Reading (one statement per line; CRLF accepted; a line ending in a backslash continues on the
 * next; '#' starts a comment):
 *   v x y z [w] | v x y z r g b   positions (w ignored); colours 0..1 -> colors (x 255,
 *                                 rounded, clamped; vertices without colour are white)
 *   vt u [v [w]]                  texcoords (w ignored, v defaults to 0)
 *   vn x y z                      obj_normals
 *   f c1 c2 c3 ...                a polygon of >= 3 corners, each v, v/vt, v//vn or v/vt/vn;
 *                                 1-based, or negative = relative to the last element defined;
 *                                 a corner may refer only to elements defined above it
 *   g name ... | o name           the current group for the faces that follow (the first name
 *                                 when several are given; `g` alone is group ""). Faces before
 *                                 any g / o go to group "". Repeated names reuse the group.
 *   usemtl mtllib s l p vp and any other statement: ignored (lines and points are not kept).
 * A file without any g or o has no groups (n_groups == 0). Per-vertex normals / uvs stay
 * NULL: OBJ attributes are per corner (face_texcoords, face_normals; HFC_MESH_NONE where a
 * corner has none).
 * Errors name the file and line: "x.obj:57: face index 123 out of range (45 vertices)",
 * "x.obj:3: bad number 'abc'", "x.obj:9: vertex 8 has a non-finite coordinate",
 * "x.obj:12: face has 2 vertices (at least 3 needed)", "x.obj:1: not a text OBJ file".
 *
 * Writing: a '#' header, v (with r g b when the mesh has colours; alpha is not kept), vt and vn
 * (the per-corner pools, or else the per-vertex uvs / normals, one per vertex), g lines where
 * the group changes (whitespace, a leading '#' or a trailing backslash in a name becomes '_'),
 * and f lines; numbers as %.9g in the C locale, so floats round-trip exactly. */
#ifndef HFC_OBJ_H
#define HFC_OBJ_H

#include <stddef.h>
#include <stdio.h>

#include "geom/hfc_mesh.h"

/* Parses a whole OBJ file held in memory (need not be NUL-terminated); label names it in
 * messages. *out is owned by the caller: hfc_mesh_free. */
int hfc_obj_parse(const void *buf, size_t n, const char *label, hfc_mesh **out);
/* Reads path and parses it; messages start with path. */
int hfc_obj_read(const char *path, hfc_mesh **out);

/* Writes m (validated first) to path atomically. */
int hfc_obj_write(const char *path, const hfc_mesh *m);
/* Writes m to an open stream; label names it in messages. */
int hfc_obj_write_fp(FILE *fp, const char *label, const hfc_mesh *m);

#endif
