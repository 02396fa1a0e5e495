/* libFuzzer target for the PLY reader: any input must either fail cleanly or give a mesh that
 * validates, writes (binary and ascii) and reads back with the same counts. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geom/hfc_mesh.h"
#include "io/hfc_ply.h"

static void round_trip(const hfc_mesh *m, hfc_ply_format fmt) {
  char *buf = NULL;
  size_t n = 0;
  FILE *fp = open_memstream(&buf, &n);
  if (!fp) return;
  int rc = hfc_ply_write_fp(fp, "mem.ply", m, fmt);
  fclose(fp);
  if (rc < 0) abort(); /* a parsed mesh is valid, so it must write */
  hfc_mesh *r;
  if (hfc_ply_parse(buf, n, "mem.ply", &r) < 0) abort();
  if (r->n_vertices != m->n_vertices || r->n_faces != m->n_faces ||
      hfc_mesh_n_corners(r) != hfc_mesh_n_corners(m) ||
      memcmp(r->face_vertices, m->face_vertices, hfc_mesh_n_corners(m) * sizeof(uint32_t)) != 0)
    abort();
  if (fmt == HFC_PLY_BINARY_LE &&
      memcmp(r->positions, m->positions, 3 * m->n_vertices * sizeof(float)) != 0)
    abort();
  hfc_mesh_free(r);
  free(buf);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_mesh *m;
  if (hfc_ply_parse(data, size, "fuzz.ply", &m) < 0) return 0;
  if (hfc_mesh_validate(m, "fuzz.ply") < 0) abort();
  /* Writing is linear in the mesh; keep the iterations fast on big (valid) inputs. */
  if (m->n_vertices + hfc_mesh_n_corners(m) < 100000) {
    round_trip(m, HFC_PLY_BINARY_LE);
    round_trip(m, HFC_PLY_ASCII);
  }
  hfc_mesh_free(m);
  return 0;
}
