/* libFuzzer target for the OBJ reader: any input must either fail cleanly or give a mesh that
 * validates, survives group extraction and triangulation, and writes and reads back with the
 * same topology. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geom/hfc_mesh.h"
#include "io/hfc_obj.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_mesh *m;
  if (hfc_obj_parse(data, size, "fuzz.obj", &m) < 0) return 0;
  if (hfc_mesh_validate(m, "fuzz.obj") < 0) abort();
  hfc_mesh *t;
  if (hfc_mesh_triangulate(m, &t) < 0 || hfc_mesh_validate(t, "tri") < 0) abort();
  hfc_mesh_free(t);
  if (m->n_groups) {
    hfc_mesh *g;
    if (hfc_mesh_extract_group(m, m->group_names[m->n_groups - 1], &g, NULL) < 0 ||
        hfc_mesh_validate(g, "group") < 0)
      abort();
    hfc_mesh_free(g);
  }
  char *buf = NULL;
  size_t n = 0;
  FILE *fp = open_memstream(&buf, &n);
  if (fp) {
    int rc = hfc_obj_write_fp(fp, "mem.obj", m);
    fclose(fp);
    if (rc < 0) abort();
    hfc_mesh *r;
    if (hfc_obj_parse(buf, n, "mem.obj", &r) < 0) abort();
    size_t nc = hfc_mesh_n_corners(m);
    if (r->n_vertices != m->n_vertices || r->n_faces != m->n_faces || hfc_mesh_n_corners(r) != nc ||
        memcmp(r->face_vertices, m->face_vertices, nc * sizeof(uint32_t)) != 0 ||
        r->n_texcoords != m->n_texcoords || r->n_obj_normals != m->n_obj_normals)
      abort();
    hfc_mesh_free(r);
    free(buf);
  }
  hfc_mesh_free(m);
  return 0;
}
