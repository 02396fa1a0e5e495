/* Test meshes for the render tests (test_raster.c, test_sh.c, test_lightfit.c): a closed UV
 * sphere with outward normals. Test-only; static functions. */
#ifndef RENDER_TEST_MESH_H
#define RENDER_TEST_MESH_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

typedef struct test_sphere {
  size_t n_vertices, n_triangles;
  double *pos;     /* [3 n] */
  float *normals;  /* [3 n] */
  float *uvs;      /* [2 n]: u = longitude / 2 pi, v = 1 - latitude / pi */
  uint32_t *tris;  /* [3 m], counter-clockwise seen from outside */
} test_sphere;

/* Sphere of radius r around c with n_lat rings of latitude (>= 2) and n_lon segments. */
static inline test_sphere test_sphere_make(const double c[3], double r, int n_lat, int n_lon) {
  test_sphere s;
  s.n_vertices = 2 + (size_t)(n_lat - 1) * (size_t)n_lon;
  s.n_triangles = 2 * (size_t)n_lon * (size_t)(n_lat - 1);
  s.pos = malloc(3 * s.n_vertices * sizeof(double));
  s.normals = malloc(3 * s.n_vertices * sizeof(float));
  s.uvs = malloc(2 * s.n_vertices * sizeof(float));
  s.tris = malloc(3 * s.n_triangles * sizeof(uint32_t));
  const double PI = 3.14159265358979323846;
  size_t v = 0;
  double dirs[3];
  for (int i = 0; i <= n_lat; i++) {
    int n_here = (i == 0 || i == n_lat) ? 1 : n_lon;
    double th = PI * i / n_lat;
    for (int j = 0; j < n_here; j++) {
      double ph = 2 * PI * j / n_lon;
      dirs[0] = sin(th) * cos(ph);
      dirs[1] = cos(th);
      dirs[2] = sin(th) * sin(ph);
      for (int k = 0; k < 3; k++) {
        s.pos[3 * v + k] = c[k] + r * dirs[k];
        s.normals[3 * v + k] = (float)dirs[k];
      }
      s.uvs[2 * v] = (float)((double)j / n_lon);
      s.uvs[2 * v + 1] = (float)(1.0 - (double)i / n_lat);
      v++;
    }
  }
  /* ring i (1..n_lat-1) vertex j has index 1 + (i-1) n_lon + j */
#define RING(i, j) ((uint32_t)(1 + ((i) - 1) * n_lon + ((j) % n_lon)))
  size_t t = 0;
  uint32_t bottom = (uint32_t)(s.n_vertices - 1);
  for (int j = 0; j < n_lon; j++) {
    /* +y pole at the top; outward winding: (pole, next, this) is CCW seen from outside */
    s.tris[3 * t] = 0;
    s.tris[3 * t + 1] = RING(1, j + 1);
    s.tris[3 * t + 2] = RING(1, j);
    t++;
    s.tris[3 * t] = bottom;
    s.tris[3 * t + 1] = RING(n_lat - 1, j);
    s.tris[3 * t + 2] = RING(n_lat - 1, j + 1);
    t++;
  }
  for (int i = 1; i < n_lat - 1; i++)
    for (int j = 0; j < n_lon; j++) {
      uint32_t a = RING(i, j), b = RING(i, j + 1), c2 = RING(i + 1, j), d = RING(i + 1, j + 1);
      s.tris[3 * t] = a;
      s.tris[3 * t + 1] = b;
      s.tris[3 * t + 2] = d;
      t++;
      s.tris[3 * t] = a;
      s.tris[3 * t + 1] = d;
      s.tris[3 * t + 2] = c2;
      t++;
    }
#undef RING
  s.n_triangles = t;
  return s;
}

static inline void test_sphere_free(test_sphere *s) {
  free(s->pos);
  free(s->normals);
  free(s->uvs);
  free(s->tris);
}

#endif
