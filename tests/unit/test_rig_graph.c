/* rig/hfc_embgraph, hfc_rigidity, hfc_rig_landmarks, hfc_rig_preview: issue 6 criterion 3 (the
 * graph) on a sphere and on the MakeHuman body, rigidity tables and labels, landmarks against
 * MakeHuman's own keypoints, the preview picture. */
#include "hfc_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "character/hfc_character.h"
#include "character/hfc_makehuman.h"
#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_image_io.h"
#include "rig/hfc_embgraph.h"
#include "rig/hfc_rig_landmarks.h"
#include "rig/hfc_rig_preview.h"
#include "rig/hfc_rigidity.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* UV sphere of radius r: two poles and nlat - 1 rings of nlon vertices; triangles. */
static hfc_mesh *make_sphere(int nlat, int nlon, double r) {
  size_t nv = 2 + (size_t)(nlat - 1) * nlon, nf = 2 * (size_t)nlon * (nlat - 1);
  hfc_mesh *m = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(nv, nf, 3 * nf, 0, &m));
  size_t v = 0;
  m->positions[3 * v + 1] = (float)r;
  v++;
  for (int i = 1; i < nlat; i++)
    for (int j = 0; j < nlon; j++) {
      double th = M_PI * i / nlat, ph = 2 * M_PI * j / nlon;
      m->positions[3 * v] = (float)(r * sin(th) * cos(ph));
      m->positions[3 * v + 1] = (float)(r * cos(th));
      m->positions[3 * v + 2] = (float)(r * sin(th) * sin(ph));
      v++;
    }
  m->positions[3 * v + 1] = (float)-r;
  uint32_t south = (uint32_t)v;
  size_t f = 0;
#define RING(i, j) ((uint32_t)(1 + (size_t)((i)-1) * nlon + (size_t)(((j) + nlon) % nlon)))
#define TRI(a, b, c)                      \
  do {                                    \
    m->face_vertices[3 * f] = (a);        \
    m->face_vertices[3 * f + 1] = (b);    \
    m->face_vertices[3 * f + 2] = (c);    \
    f++;                                  \
    m->face_offsets[f] = (uint32_t)(3 * f); \
  } while (0)
  for (int j = 0; j < nlon; j++) TRI(0, RING(1, j + 1), RING(1, j));
  for (int i = 1; i < nlat - 1; i++)
    for (int j = 0; j < nlon; j++) {
      TRI(RING(i, j), RING(i, j + 1), RING(i + 1, j));
      TRI(RING(i, j + 1), RING(i + 1, j + 1), RING(i + 1, j));
    }
  for (int j = 0; j < nlon; j++) TRI(south, RING(nlat - 1, j), RING(nlat - 1, j + 1));
  assert_int_equal(f, nf);
  HFC_ASSERT_OK(hfc_mesh_validate(m, "sphere"));
  return m;
}

/* The criterion-3 checks, and a few more invariants, on a built graph. */
static void check_graph(const hfc_embgraph *g, size_t requested, const char *what) {
  hfc_embgraph_stats st;
  HFC_ASSERT_OK(hfc_embgraph_stats_compute(g, &st));
  printf("%s: K=%zu (requested %zu), components %zu, uncovered %zu, max |sum w - 1| = %.3g, "
         "max nn/radius %.3f, mean degree %.2f, mean radius %.4g\n",
         what, st.n_nodes, requested, st.n_graph_components, st.n_uncovered,
         st.max_weight_error, st.max_nn_ratio, st.mean_degree, st.mean_radius);
  HFC_ASSERT_NEAR((double)st.n_nodes, (double)requested, 0.02 * (double)requested);
  assert_int_equal(st.n_graph_components, 1);
  assert_int_equal(st.n_uncovered, 0);
  HFC_ASSERT_NEAR(st.max_weight_error, 0, 1e-9);
  assert_true(st.max_nn_ratio <= 2.0);
  assert_true(st.mean_degree >= 3.0); /* a surface tiling: about 6 neighbours per node */
  /* every vertex's first slot is its Voronoi node; the graph is symmetric */
  for (size_t v = 0; v < g->n_vertices; v++)
    assert_int_equal(g->vertex_nodes[v * g->n_vertex_nodes], (int32_t)g->region[v]);
  for (size_t a = 0; a < g->n_nodes; a++)
    for (uint32_t e = g->edge_offsets[a]; e < g->edge_offsets[a + 1]; e++) {
      uint32_t b = g->edges[e];
      assert_true(b != a);
      int found = 0;
      for (uint32_t f = g->edge_offsets[b]; f < g->edge_offsets[b + 1]; f++) found |= g->edges[f] == a;
      assert_true(found);
    }
}

static void test_graph_sphere(void **state) {
  (void)state;
  hfc_mesh *m = make_sphere(40, 80, 1.0);
  hfc_embgraph *g = NULL, *g2 = NULL;
  hfc_embgraph_opts o;
  hfc_embgraph_opts_default(&o);
  double t0 = now_s();
  HFC_ASSERT_OK(hfc_embgraph_build(m, &o, "sphere", &g));
  printf("sphere %zu vertices: %.3f s\n", m->n_vertices, now_s() - t0);
  size_t want = (size_t)floor((double)m->n_vertices / 8 + 0.5);
  check_graph(g, want, "sphere default");
  /* nodes spread evenly: on the unit sphere with K nodes, spacing ~ sqrt(4 pi / K) */
  double spacing = sqrt(4 * M_PI / (double)g->n_nodes);
  hfc_embgraph_stats st;
  HFC_ASSERT_OK(hfc_embgraph_stats_compute(g, &st));
  assert_true(st.mean_radius > 0.8 * spacing && st.mean_radius < 2.5 * spacing);
  /* deterministic */
  HFC_ASSERT_OK(hfc_embgraph_build(m, &o, "sphere", &g2));
  assert_memory_equal(g->node_vertex, g2->node_vertex, g->n_nodes * sizeof *g->node_vertex);
  assert_memory_equal(g->vertex_weights, g2->vertex_weights,
                      g->n_vertices * g->n_vertex_nodes * sizeof *g->vertex_weights);
  hfc_embgraph_free(g2);
  g2 = NULL;
  /* an explicit K and 8 slots */
  o.n_nodes = 100;
  o.n_vertex_nodes = 8;
  HFC_ASSERT_OK(hfc_embgraph_build(m, &o, "sphere", &g2));
  check_graph(g2, 100, "sphere K=100");
  /* into a character: passes the contract's validation */
  hfc_character *c = NULL;
  HFC_ASSERT_OK(hfc_character_create(&c));
  HFC_ASSERT_OK(hfc_mesh_clone(m, &c->mesh));
  HFC_ASSERT_OK(hfc_skeleton_alloc(&c->skeleton, 1, 0));
  snprintf(c->skeleton.names[0], HFC_CHARACTER_NAME_MAX, "root");
  c->n_influences = 1;
  c->skin_joints = calloc(m->n_vertices, sizeof *c->skin_joints);
  c->skin_weights = malloc(m->n_vertices * sizeof *c->skin_weights);
  for (size_t i = 0; i < m->n_vertices; i++) c->skin_weights[i] = 1.0f;
  HFC_ASSERT_OK(hfc_embgraph_to_character(g2, c));
  HFC_ASSERT_OK(hfc_character_validate(c, "sphere"));
  HFC_ASSERT_OK(hfc_embgraph_stats_character(c, &st));
  assert_int_equal(st.n_nodes, 100);
  HFC_ASSERT_NEAR(st.max_weight_error, 0, 1e-9);
  hfc_character_free(c);
  /* bad options */
  o.n_nodes = m->n_vertices + 1;
  HFC_ASSERT_FAILS_WITH(hfc_embgraph_build(m, &o, "sphere", &g2), "nodes requested");
  o.n_nodes = 0;
  o.n_vertex_nodes = 17;
  HFC_ASSERT_FAILS_WITH(hfc_embgraph_build(m, &o, "sphere", &g2), "nodes per vertex");
  hfc_embgraph_free(g);
  hfc_embgraph_free(g2);
  hfc_mesh_free(m);
}

static void test_graph_components(void **state) {
  (void)state;
  /* two triangles that share nothing, plus an unused vertex */
  hfc_mesh *m = NULL;
  HFC_ASSERT_OK(hfc_mesh_create(7, 2, 6, 0, &m));
  for (int i = 0; i < 7; i++) {
    m->positions[3 * i] = (float)i;
    m->positions[3 * i + 1] = (float)(i % 2);
  }
  const uint32_t fv[6] = {0, 1, 2, 3, 4, 5};
  memcpy(m->face_vertices, fv, sizeof fv);
  m->face_offsets[1] = 3;
  m->face_offsets[2] = 6;
  size_t nc = 0, largest = 9;
  uint32_t lab[7];
  HFC_ASSERT_OK(hfc_embgraph_components(m, lab, &nc, &largest));
  assert_int_equal(nc, 3);
  assert_int_equal(largest, 0);
  assert_int_equal(lab[4], 1);
  assert_int_equal(lab[6], 2);
  hfc_embgraph *g = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_embgraph_build(m, NULL, "two.ply", &g),
                        "two.ply: mesh has 3 connected components (largest 3 of 7");
  assert_null(g);
  hfc_mesh_free(m);
}

static hfc_character *load_mh(hfc_makehuman_rig rig) {
  const char *dir = hfc_test_data_path("makehuman");
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  o.rig = rig;
  o.expressions = 0;
  hfc_character *c = NULL;
  HFC_ASSERT_OK(hfc_makehuman_load(dir, &o, &c));
  return c;
}

static void test_graph_makehuman(void **state) {
  (void)state;
  if (!hfc_test_data_dir()) skip();
  hfc_character *c = load_mh(HFC_MAKEHUMAN_RIG_CMU_MB);
  hfc_embgraph *g = NULL;
  double t0 = now_s();
  HFC_ASSERT_OK(hfc_embgraph_build(c->mesh, NULL, "makehuman", &g));
  printf("makehuman %zu vertices: graph in %.3f s\n", c->mesh->n_vertices, now_s() - t0);
  check_graph(g, (size_t)floor((double)c->mesh->n_vertices / 8 + 0.5), "makehuman default");
  hfc_embgraph_free(g);
  hfc_embgraph_opts o;
  hfc_embgraph_opts_default(&o);
  o.n_nodes = 700;
  HFC_ASSERT_OK(hfc_embgraph_build(c->mesh, &o, "makehuman", &g));
  check_graph(g, 700, "makehuman K=700");
  HFC_ASSERT_OK(hfc_embgraph_to_character(g, c));
  HFC_ASSERT_OK(hfc_character_validate(c, "makehuman"));
  hfc_embgraph_free(g);

  /* the preview, with the artist weights and the graph; an example for the docs on request */
  hfc_rig_preview_opts po;
  hfc_rig_preview_opts_default(&po);
  po.size = 160;
  hfc_image *img = NULL;
  HFC_ASSERT_OK(hfc_rig_preview_render(c, &po, &img));
  assert_int_equal(img->width, 320);
  assert_int_equal(img->height, 160);
  size_t fg = 0, white = 0;
  int hue_bins[12] = {0};
  for (int y = 0; y < img->height; y++) {
    const uint8_t *row = hfc_image_row(img, y);
    for (int x = 0; x < img->width; x++) {
      const uint8_t *p = row + 3 * x;
      if (p[0] == 40 && p[1] == 40 && p[2] == 40) continue;
      fg++;
      if (p[0] == 255 && p[1] == 255 && p[2] == 255) white++;
      int mx = p[0] > p[1] ? (p[0] > p[2] ? 0 : 2) : (p[1] > p[2] ? 1 : 2);
      hue_bins[mx * 4 + (p[(mx + 1) % 3] > p[(mx + 2) % 3] ? 1 : 0) + (p[mx] > 128 ? 2 : 0)]++;
    }
  }
  int used_bins = 0;
  for (int b = 0; b < 12; b++) used_bins += hue_bins[b] > 20;
  printf("preview: %zu of %d pixels drawn, %zu skeleton pixels, %d colour bins\n", fg,
         img->width * img->height, white, used_bins);
  /* the body covers roughly 10-40% of the picture; bones are drawn; joint colours vary */
  assert_true(fg > (size_t)(0.08 * img->width * img->height));
  assert_true(fg < (size_t)(0.6 * img->width * img->height));
  assert_true(white > 50);
  assert_true(used_bins >= 5);
  hfc_image_free(img);
  HFC_ASSERT_OK(hfc_rig_preview_write(hfc_test_path("preview.png"), c, &po));
  HFC_ASSERT_OK(hfc_image_read(hfc_test_path("preview.png"), &img));
  assert_int_equal(img->width, 320);
  hfc_image_free(img);
  const char *example = getenv("HFC_RIG_PREVIEW_OUT");
  if (example) {
    po.size = 512;
    HFC_ASSERT_OK(hfc_rig_preview_write(example, c, &po));
  }
  po.size = 8;
  HFC_ASSERT_FAILS_WITH(hfc_rig_preview_render(c, &po, &img), "size 8");
  hfc_character_free(c);
}

static void test_rigidity_tables(void **state) {
  (void)state;
  hfc_rigidity_table *t = NULL;
  HFC_ASSERT_OK(hfc_rigidity_table_default(&t));
  float w = 0;
  HFC_ASSERT_OK(hfc_rigidity_table_lookup(t, "skin", &w));
  HFC_ASSERT_NEAR(w, 50, 0);
  HFC_ASSERT_OK(hfc_rigidity_table_lookup(t, "skirt", &w));
  HFC_ASSERT_NEAR(w, 5, 0);
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_table_lookup(t, "armour", &w), "'armour'");
  const char *tab = "# my table\nskin 40   # softer skin\n\narmour 250\n";
  HFC_ASSERT_OK(hfc_rigidity_table_parse(t, tab, strlen(tab), "t.txt"));
  HFC_ASSERT_OK(hfc_rigidity_table_lookup(t, "skin", &w));
  HFC_ASSERT_NEAR(w, 40, 0);
  HFC_ASSERT_OK(hfc_rigidity_table_lookup(t, "armour", &w));
  HFC_ASSERT_NEAR(w, 250, 0);
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_table_parse(t, "skin\n", 5, "t.txt"), "t.txt: line 1");
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_table_parse(t, "a 1\nb -3\n", 8, "t.txt"),
                        "t.txt: line 2: weight '-3'");
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_table_parse(t, "a b c\n", 6, "t.txt"), "line 1");
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_table_parse(t, "a/b 3\n", 6, "t.txt"), "bad label 'a/b'");
  /* labels: names and plain numbers */
  const char *lab = "# per vertex\nskin\nskirt\n\n7.5\narmour\n";
  float s[4] = {0};
  HFC_ASSERT_OK(hfc_rigidity_labels_parse(t, lab, strlen(lab), "l.txt", 4, s));
  HFC_ASSERT_NEAR(s[0], 40, 0);
  HFC_ASSERT_NEAR(s[1], 5, 0);
  HFC_ASSERT_NEAR(s[2], 7.5, 0);
  HFC_ASSERT_NEAR(s[3], 250, 0);
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_labels_parse(t, lab, strlen(lab), "l.txt", 5, s),
                        "l.txt: 4 labels, but the mesh has 5 vertices");
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_labels_parse(t, lab, strlen(lab), "l.txt", 3, s),
                        "l.txt: 4 labels, but the mesh has 3 vertices");
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_labels_parse(t, "skin\nsatin\n", 11, "l.txt", 2, s),
                        "l.txt: line 2: label 'satin'");
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_labels_parse(t, "-1\n", 3, "l.txt", 1, s), "negative");
  /* files */
  hfc_test_write_file(hfc_test_path("labels.txt"), lab, strlen(lab));
  HFC_ASSERT_OK(hfc_rigidity_labels_read(t, hfc_test_path("labels.txt"), 4, s));
  HFC_ASSERT_NEAR(s[3], 250, 0);
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_labels_read(t, hfc_test_path("none.txt"), 4, s), "none.txt");
  hfc_test_write_file(hfc_test_path("table.txt"), "skin 33\n", 8);
  HFC_ASSERT_OK(hfc_rigidity_table_read(t, hfc_test_path("table.txt")));
  HFC_ASSERT_OK(hfc_rigidity_table_lookup(t, "skin", &w));
  HFC_ASSERT_NEAR(w, 33, 0);
  hfc_rigidity_table_free(t);
}

static void test_rigidity_albedo(void **state) {
  (void)state;
  enum { N = 300 };
  float rgb[3 * N], s[N];
  int32_t cl[N];
  hfc_test_rng rng = {12345};
  /* 150 skin-toned vertices, 100 blue ones, 50 dark grey ones, with +-0.03 noise */
  const float base[3][3] = {{0.87f, 0.66f, 0.55f}, {0.15f, 0.25f, 0.65f}, {0.2f, 0.2f, 0.2f}};
  for (int i = 0; i < N; i++) {
    int k = i < 150 ? 0 : i < 250 ? 1 : 2;
    for (int j = 0; j < 3; j++)
      rgb[3 * i + j] = base[k][j] + (float)(0.06 * (hfc_test_rng_uniform(&rng) - 0.5));
  }
  hfc_rigidity_table *t = NULL;
  HFC_ASSERT_OK(hfc_rigidity_table_default(&t));
  hfc_rigidity_albedo_opts o;
  hfc_rigidity_albedo_opts_default(&o);
  o.n_clusters = 3;
  hfc_rigidity_clusters info;
  HFC_ASSERT_OK(hfc_rigidity_from_colors(t, rgb, N, &o, s, cl, &info));
  assert_int_equal(info.n_clusters, 3);
  /* sorted by decreasing L*: skin, blue, grey */
  assert_int_equal(info.count[0], 150);
  assert_int_equal(info.count[1], 100);
  assert_int_equal(info.count[2], 50);
  assert_true(info.is_skin[0] && !info.is_skin[1] && !info.is_skin[2]);
  assert_string_equal(info.label[0], "skin");
  assert_string_equal(info.label[1], "cloth");
  HFC_ASSERT_NEAR(info.mean_rgb[0][0], 0.87, 0.01);
  for (int i = 0; i < N; i++) HFC_ASSERT_NEAR(s[i], i < 150 ? 50 : 10, 0);
  assert_int_equal(cl[0], 0);
  assert_int_equal(cl[299], 2);
  /* the user's mapping */
  const char *labels[3] = {"face", "skirt", "shoes"};
  o.cluster_labels = labels;
  HFC_ASSERT_OK(hfc_rigidity_from_colors(t, rgb, N, &o, s, NULL, NULL));
  HFC_ASSERT_NEAR(s[0], 100, 0);
  HFC_ASSERT_NEAR(s[200], 5, 0);
  HFC_ASSERT_NEAR(s[299], 100, 0);
  labels[1] = "velvet";
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_from_colors(t, rgb, N, &o, s, NULL, NULL), "'velvet'");
  o.cluster_labels = NULL;
  o.n_clusters = 0;
  HFC_ASSERT_FAILS_WITH(hfc_rigidity_from_colors(t, rgb, N, &o, s, NULL, NULL), "0 clusters");
  /* through a character with vertex colours */
  hfc_character *c = NULL;
  HFC_ASSERT_OK(hfc_character_create(&c));
  HFC_ASSERT_OK(hfc_mesh_create(N, 0, 0, HFC_MESH_COLORS, &c->mesh));
  for (int i = 0; i < N; i++)
    for (int j = 0; j < 3; j++) c->mesh->colors[4 * i + j] = (uint8_t)lround(255 * rgb[3 * i + j]);
  hfc_rigidity_albedo_opts_default(&o);
  o.n_clusters = 3;
  HFC_ASSERT_OK(hfc_rigidity_from_albedo(c, t, &o, &info));
  assert_non_null(c->rigidity);
  HFC_ASSERT_NEAR(c->rigidity[10], 50, 0);
  HFC_ASSERT_NEAR(c->rigidity[260], 10, 0);
  hfc_character_free(c);
  hfc_rigidity_table_free(t);
}

static void dist_stats(const double *a, const double *b, int from, int to, double *rms,
                       double *mx) {
  double s = 0;
  *mx = 0;
  for (int l = from; l < to; l++) {
    double d = 0;
    for (int r = 0; r < 3; r++) d += (a[3 * l + r] - b[3 * l + r]) * (a[3 * l + r] - b[3 * l + r]);
    s += d;
    if (sqrt(d) > *mx) *mx = sqrt(d);
  }
  *rms = sqrt(s / (to - from));
}

static void test_landmarks_makehuman(void **state) {
  (void)state;
  if (!hfc_test_data_dir()) skip();
  assert_string_equal(hfc_rig_landmark_info_get(0)->name, "nose");
  assert_int_equal(hfc_rig_landmark_info_get(25)->face70, 48);
  assert_int_equal(hfc_rig_landmark_info_get(25)->kp137, 67 + 48);
  assert_int_equal(hfc_rig_landmark_info_get(15)->body25, 19);
  assert_null(hfc_rig_landmark_info_get(27));
  for (int l = 0; l < HFC_RIG_N_LANDMARKS; l++) {
    const hfc_rig_landmark_info *li = hfc_rig_landmark_info_get(l);
    assert_true(li->kp137 == (li->body25 >= 0 ? li->body25 : 67 + li->face70));
  }
  hfc_character *c = load_mh(HFC_MAKEHUMAN_RIG_CMU_MB);
  double kp[3 * 137], ref[3 * 27], got[3 * 27];
  HFC_ASSERT_OK(hfc_makehuman_landmark_positions(c, NULL, kp));
  for (int l = 0; l < 27; l++)
    memcpy(&ref[3 * l], &kp[3 * hfc_rig_landmark_info_get(l)->kp137], sizeof(double[3]));
  /* known asset: MakeHuman's own keypoints, subset */
  hfc_character *k = NULL;
  HFC_ASSERT_OK(hfc_character_clone(c, &k));
  HFC_ASSERT_OK(hfc_rig_landmarks_from_makehuman(k));
  assert_int_equal(k->n_landmarks, 27);
  assert_string_equal(k->landmark_names[26], "lmouth");
  HFC_ASSERT_OK(hfc_rig_landmarks_rest(k, got));
  for (int i = 0; i < 81; i++) HFC_ASSERT_NEAR(got[i], ref[i], 1e-12);
  HFC_ASSERT_OK(hfc_character_validate(k, "mh"));
  HFC_ASSERT_FAILS_WITH(hfc_rig_landmarks_from_makehuman(k), "got 27");
  hfc_character_free(k);
  /* automatic, on the cmu_mb skeleton with its artist weights */
  HFC_ASSERT_OK(hfc_rig_landmarks_attach(c, NULL, "mh"));
  HFC_ASSERT_OK(hfc_character_validate(c, "mh"));
  HFC_ASSERT_OK(hfc_rig_landmarks_rest(c, got));
  double rms, mx;
  printf("landmark errors vs MakeHuman's keypoints (cm):");
  for (int l = 0; l < 27; l++) {
    double d = 0;
    for (int r = 0; r < 3; r++) d += (got[3 * l + r] - ref[3 * l + r]) * (got[3 * l + r] - ref[3 * l + r]);
    printf(" %s %.1f", hfc_rig_landmark_info_get(l)->name, 100 * sqrt(d));
  }
  printf("\n");
  dist_stats(got, ref, 1, 15, &rms, &mx);
  printf("joints 1..14: rms %.2f cm, max %.2f cm\n", 100 * rms, 100 * mx);
  assert_true(mx < 1e-3); /* the same joints: cmu_mb's bones start where the default rig's do */
  dist_stats(got, ref, 15, 21, &rms, &mx);
  printf("feet: rms %.2f cm, max %.2f cm\n", 100 * rms, 100 * mx);
  assert_true(mx < 0.015);
  dist_stats(got, ref, 21, 27, &rms, &mx);
  printf("face: rms %.2f cm, max %.2f cm\n", 100 * rms, 100 * mx);
  assert_true(mx < 0.02);
  HFC_ASSERT_NEAR(got[0], ref[0], 0.01); /* nose */
  HFC_ASSERT_NEAR(got[1], ref[1], 0.02);
  /* the caller's joints and vertices */
  const char *names[27] = {0};
  names[1] = "Spine";
  int32_t verts[27];
  for (int l = 0; l < 27; l++) verts[l] = -1;
  verts[0] = 100;
  hfc_rig_landmark_opts lo = {names, verts};
  HFC_ASSERT_OK(hfc_rig_landmarks_attach(c, &lo, "mh"));
  assert_int_equal(c->landmark_joints[1], hfc_skeleton_find(&c->skeleton, "Spine"));
  HFC_ASSERT_OK(hfc_rig_landmarks_rest(c, got));
  for (int r = 0; r < 3; r++) HFC_ASSERT_NEAR(got[r], c->mesh->positions[300 + r], 1e-6);
  names[3] = "Elbow";
  HFC_ASSERT_FAILS_WITH(hfc_rig_landmarks_attach(c, &lo, "mh"), "mh: landmark 'relbow': no joint 'Elbow'");
  names[3] = NULL;
  verts[5] = 1 << 30;
  HFC_ASSERT_FAILS_WITH(hfc_rig_landmarks_attach(c, &lo, "mh"), "out of range");
  hfc_character_free(c);
  /* the default rig: other joint names, same places */
  c = load_mh(HFC_MAKEHUMAN_RIG_DEFAULT);
  HFC_ASSERT_OK(hfc_rig_landmarks_attach(c, NULL, "mh-default"));
  HFC_ASSERT_OK(hfc_rig_landmarks_rest(c, got));
  dist_stats(got, ref, 1, 15, &rms, &mx);
  printf("default rig joints 1..14: rms %.2f cm, max %.2f cm\n", 100 * rms, 100 * mx);
  assert_true(mx < 0.04);
  hfc_character_free(c);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_graph_sphere),       cmocka_unit_test(test_graph_components),
      cmocka_unit_test(test_graph_makehuman),    cmocka_unit_test(test_rigidity_tables),
      cmocka_unit_test(test_rigidity_albedo),    cmocka_unit_test(test_landmarks_makehuman),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
