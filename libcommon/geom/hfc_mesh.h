/* The one mesh / point-cloud struct of hifecap.
 *
 * Memory layout (every array is a plain malloc'ed block owned by the mesh; hfc_mesh_free
 * releases each with free(), so a caller may replace one with its own malloc'ed array):
 *
 *   Per vertex (n_vertices of them, indexed 0..n_vertices-1):
 *     positions [3 * n_vertices]  x y z, interleaved; never NULL (a point cloud is a mesh
 *                                 with n_faces == 0)
 *     normals   [3 * n_vertices]  nx ny nz, or NULL
 *     colors    [4 * n_vertices]  R G B A bytes, or NULL; alpha is 255 unless has_alpha
 *     uvs       [2 * n_vertices]  per-vertex texture coordinates (PLY u v / s t), or NULL
 *
 *   Polygons (n_faces of them, each with >= 3 corners):
 *     face_offsets  [n_faces + 1]  face f owns corners face_offsets[f] ..
 *                                  face_offsets[f + 1] - 1; face_offsets[0] == 0;
 *                                  n_corners == face_offsets[n_faces]; never NULL
 *     face_vertices [n_corners]    vertex index of each corner, counter-clockwise seen from
 *                                  the front as the file has it; never NULL
 *
 *   Per-corner attribute streams (what OBJ `vt` and `vn` hold; PLY face `texcoord` lists):
 *     texcoords      [2 * n_texcoords]     u v pool, or NULL when n_texcoords == 0
 *     face_texcoords [n_corners]           index into texcoords per corner, HFC_MESH_NONE for a
 *                                          corner without one; NULL when no corner has one
 *     obj_normals    [3 * n_obj_normals]   normal pool (OBJ `vn`), or NULL when empty
 *     face_normals   [n_corners]           index into obj_normals per corner (not one normal
 *                                          per face), HFC_MESH_NONE or NULL as above
 *
 *   Groups (OBJ `g` / `o`):
 *     group_names [n_groups]  owned NUL-terminated names, unique; NULL when n_groups == 0
 *     face_groups [n_faces]   group index of each face; NULL when n_groups == 0
 *
 * Indices are uint32_t: n_vertices, n_corners, n_texcoords and n_obj_normals are at most
 * HFC_MESH_MAX_COUNT. hfc_mesh_validate checks every invariant above. */
#ifndef HFC_MESH_H
#define HFC_MESH_H

#include <stddef.h>
#include <stdint.h>

/* "No attribute" in face_texcoords / face_normals. */
#define HFC_MESH_NONE UINT32_MAX
/* Largest element count (so that every index fits below HFC_MESH_NONE). */
#define HFC_MESH_MAX_COUNT ((size_t)UINT32_MAX - 1)

typedef struct hfc_mesh {
  size_t n_vertices;
  float *positions;
  float *normals;
  uint8_t *colors;
  int has_alpha; /* 1: colors[4i+3] came from the file and is written back */
  float *uvs;

  size_t n_faces;
  uint32_t *face_offsets;
  uint32_t *face_vertices;

  size_t n_texcoords;
  float *texcoords;
  uint32_t *face_texcoords;
  size_t n_obj_normals;
  float *obj_normals;
  uint32_t *face_normals;

  size_t n_groups;
  char **group_names;
  uint32_t *face_groups;
} hfc_mesh;

/* Optional arrays for hfc_mesh_create. */
enum {
  HFC_MESH_NORMALS = 1u << 0,        /* normals */
  HFC_MESH_COLORS = 1u << 1,         /* colors (opaque; set has_alpha yourself) */
  HFC_MESH_UVS = 1u << 2,            /* uvs */
  HFC_MESH_FACE_TEXCOORDS = 1u << 3, /* face_texcoords, all HFC_MESH_NONE */
  HFC_MESH_FACE_NORMALS = 1u << 4    /* face_normals, all HFC_MESH_NONE */
};

static inline size_t hfc_mesh_n_corners(const hfc_mesh *m) {
  return m->face_offsets ? m->face_offsets[m->n_faces] : 0;
}
static inline uint32_t hfc_mesh_face_size(const hfc_mesh *m, size_t f) {
  return m->face_offsets[f + 1] - m->face_offsets[f];
}

/* New mesh with zeroed positions (and the arrays named in attrs; colors start opaque black),
 * n_faces + 1 zeroed face_offsets and n_corners zeroed face_vertices: the caller fills
 * face_offsets[1..n_faces] and face_vertices. No groups, no texcoord / normal pools.
 * *out is owned by the caller: hfc_mesh_free. */
int hfc_mesh_create(size_t n_vertices, size_t n_faces, size_t n_corners, unsigned attrs,
                    hfc_mesh **out);
/* Frees the mesh and every array in it. NULL is a no-op. */
void hfc_mesh_free(hfc_mesh *m);
/* Deep copy. *out is owned by the caller. */
int hfc_mesh_clone(const hfc_mesh *m, hfc_mesh **out);

/* Index of the group called name, or -1. */
int64_t hfc_mesh_find_group(const hfc_mesh *m, const char *name);
/* Appends a group (name copied) and returns its index (>= 0), or the index of the existing
 * group of that name. The first group allocates face_groups, every face in group 0. */
int64_t hfc_mesh_add_group(hfc_mesh *m, const char *name);

/* New mesh with only the faces whose keep_face[f] is non-zero. Vertices used by those faces
 * are kept in their original order (so a group occupying vertices 0..k-1 keeps its indices),
 * with every per-vertex array; texcoord and OBJ-normal pools are compacted the same way; only
 * the groups still used are kept. When vertex_map is not NULL, *vertex_map receives
 * [out->n_vertices] original vertex indices (caller frees with free()). */
int hfc_mesh_extract_faces(const hfc_mesh *m, const uint8_t *keep_face, hfc_mesh **out,
                           uint32_t **vertex_map);
/* hfc_mesh_extract_faces for the faces of one group ("body" of the MakeHuman base mesh).
 * HFC_EINVAL, naming the group, when the mesh has no such group. */
int hfc_mesh_extract_group(const hfc_mesh *m, const char *group, hfc_mesh **out,
                           uint32_t **vertex_map);

/* New mesh in which each face of k corners becomes the k - 2 triangles (c0, ci, ci+1) of a
 * fan, in order; every per-vertex array, per-corner stream and face group is carried over.
 * Exact for convex faces (all MakeHuman and ICT quads). */
int hfc_mesh_triangulate(const hfc_mesh *m, hfc_mesh **out);

/* Checks every invariant of the layout: arrays present, face_offsets starting at 0 and
 * growing by >= 3, indices in range, positions / normals / uvs / texcoords finite, group names
 * present and unique. The message starts with label (a file name): "x.ply: face 7 has vertex
 * index 99 out of range (45 vertices)". */
int hfc_mesh_validate(const hfc_mesh *m, const char *label);

/* Axis-aligned bounds of the positions. HFC_EINVAL for a mesh without vertices. */
int hfc_mesh_bounds(const hfc_mesh *m, float lo[3], float hi[3]);

#endif
