/* PLY meshes and point clouds (Turk's polygon file format), read and written.
 *
 * Reading: format ascii, binary_little_endian or binary_big_endian 1.0.
 *   element vertex: x y z (required; any numeric type, any order among other properties),
 *     nx ny nz (or normal_x normal_y normal_z), red green blue [alpha] (or diffuse_*; uchar as
 *     is, float/double 0..1 scaled by 255, ushort 0..65535 scaled to 0..255, other integers
 *     clamped), u v (or s t, texture_u texture_v, texture_s texture_t). A partial set (nx
 *     without ny) is skipped like any unknown property.
 *   element face: a list property vertex_indices (or vertex_index) with any integer count and
 *     item types; an optional list texcoord (2 numbers per corner, as MeshLab writes it) fills
 *     texcoords / face_texcoords.
 *   Types: char uchar short ushort int uint float double and int8 uint8 int16 uint16 int32
 *   uint32 float32 float64. Unknown properties (scalar or list), unknown elements, comment and
 *   obj_info lines are skipped.
 * Hostile input is rejected with one message naming the file (and, for ascii data and for the
 * header, the line): a header without end_header, an unknown format or type, declared counts
 * that cannot fit in the bytes that follow ("x.ply: truncated: ..."; checked before any array
 * is allocated, so "element vertex 4000000000" in a 100-byte file fails at once), negative or
 * oversized list counts, faces with fewer than 3 vertices, vertex indices out of range, and
 * non-finite (or beyond float range) positions, normals and texture coordinates
 * ("x.ply: vertex 12 has a non-finite coordinate").
 *
 * Writing: ascii (numbers as %.9g in the C locale, so floats round-trip exactly) or
 * binary_little_endian; positions as float x y z, then nx ny nz, u v, uchar red green blue
 * [alpha] when the mesh has them; faces as `list uchar int vertex_indices` (a wider count type
 * for faces over 255 corners) plus `list uchar float texcoord` when the mesh has per-corner
 * texcoords. Groups and OBJ normal streams (face_normals) have no PLY form and are not written. */
#ifndef HFC_PLY_H
#define HFC_PLY_H

#include <stddef.h>
#include <stdio.h>

#include "geom/hfc_mesh.h"

typedef enum hfc_ply_format {
  HFC_PLY_BINARY_LE = 0, /* compact and fast: the default for point clouds */
  HFC_PLY_ASCII = 1
} hfc_ply_format;

/* Parses a whole PLY file held in memory (buf need not be NUL-terminated). label names the
 * source in messages ("scan.ply"). *out is owned by the caller: hfc_mesh_free. */
int hfc_ply_parse(const void *buf, size_t n, const char *label, hfc_mesh **out);
/* Reads path and parses it; messages start with path. */
int hfc_ply_read(const char *path, hfc_mesh **out);

/* Writes m (validated first) to path atomically (core/hfc_atomic.h). */
int hfc_ply_write(const char *path, const hfc_mesh *m, hfc_ply_format fmt);
/* Writes m to an open stream (a memory stream in tests); label names it in messages. */
int hfc_ply_write_fp(FILE *fp, const char *label, const hfc_mesh *m, hfc_ply_format fmt);

#endif
