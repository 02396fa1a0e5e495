/* Rigidity weights s_i (METHOD.md sections 2-4; DDC's labels: s < 20 is loose cloth), from a
 * per-vertex label file or from the albedo.
 *
 * Built-in label -> weight table (the one docs/character.md uses for MakeHuman, extended):
 *   skirt 5, dress 5, loose 5, coat 8, shirt 10, pants 10, tights 15, cloth 10,
 *   skin 50, hair 100, face 100, hands 100, feet 100, shoes 100.
 * A table file overrides or extends it: text, '#' comments and blank lines ignored, one
 * "label weight" pair per line (label: 1..63 characters of [A-Za-z0-9_.-], weight a finite
 * number >= 0); a label already in the table takes the new weight.
 *
 * Label file (one label per vertex): text, '#' comments and blank lines ignored, then exactly
 * one entry per vertex in vertex order, one per line: a label of the table, or a plain number
 * (taken as s_i itself). A file with a different number of entries is refused:
 * "labels.txt: 5012 labels, but the mesh has 5100 vertices".
 *
 * From the albedo: k-means (k-means++ seeding from a fixed seed, Lloyd iterations) of the
 * per-vertex colours in CIE L*a*b* (sRGB D65). Each cluster gets a label: the user's per-cluster
 * labels when given, else "skin" for a cluster whose mean colour is skin-toned (in YCbCr of its
 * sRGB mean: 77 <= Cb <= 127 and 133 <= Cr <= 173, Chai & Ngan 1999) and opts.cloth_label
 * ("cloth") otherwise. */
#ifndef HFC_RIGIDITY_H
#define HFC_RIGIDITY_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"
#include "geom/hfc_mesh.h"

#define HFC_RIGIDITY_LABEL_MAX 64

typedef struct hfc_rigidity_entry {
  char label[HFC_RIGIDITY_LABEL_MAX];
  float weight;
} hfc_rigidity_entry;

/* Owned by the caller: hfc_rigidity_table_free. */
typedef struct hfc_rigidity_table {
  size_t n_entries;
  hfc_rigidity_entry *entries; /* owned */
} hfc_rigidity_table;

/* The built-in table. *out: caller frees with hfc_rigidity_table_free. */
int hfc_rigidity_table_default(hfc_rigidity_table **out);
/* Applies a table file held in memory (label names it in messages, with the line number) to t:
 * entries replaced or appended. */
int hfc_rigidity_table_parse(hfc_rigidity_table *t, const void *buf, size_t n, const char *label);
/* hfc_rigidity_table_parse of the file at path. */
int hfc_rigidity_table_read(hfc_rigidity_table *t, const char *path);
void hfc_rigidity_table_free(hfc_rigidity_table *t);
/* Weight of label; HFC_EINVAL (message naming it) when the table has no such label. */
int hfc_rigidity_table_lookup(const hfc_rigidity_table *t, const char *label, float *weight);

/* s [n_vertices] (caller's buffer) from a label file held in memory (format above). */
int hfc_rigidity_labels_parse(const hfc_rigidity_table *t, const void *buf, size_t n,
                              const char *label, size_t n_vertices, float *s);
/* The same from the file at path. */
int hfc_rigidity_labels_read(const hfc_rigidity_table *t, const char *path, size_t n_vertices,
                             float *s);

typedef struct hfc_rigidity_albedo_opts {
  int n_clusters;              /* k, 1..16; default 4 */
  int max_iterations;          /* Lloyd iterations, default 50 */
  uint64_t seed;               /* default 1 */
  const char *cloth_label;     /* borrowed; default "cloth" */
  const char *const *cluster_labels; /* borrowed; NULL or n_clusters labels (then used as is,
                                        for the clusters in their output order) */
} hfc_rigidity_albedo_opts;

void hfc_rigidity_albedo_opts_default(hfc_rigidity_albedo_opts *o);

/* Result of the albedo clustering. Clusters are sorted by decreasing L* of their mean (so that
 * the order is deterministic and a user mapping can refer to it). */
typedef struct hfc_rigidity_clusters {
  int n_clusters;
  double mean_rgb[16][3];  /* sRGB 0..1 mean colour of each cluster */
  size_t count[16];        /* vertices per cluster */
  int is_skin[16];         /* 1: the skin-tone rule holds for the mean */
  char label[16][HFC_RIGIDITY_LABEL_MAX];
} hfc_rigidity_clusters;

/* s [n_vertices] (caller's) from per-vertex colours rgb [3 n_vertices] (sRGB, 0..1; borrowed).
 * cluster_of [n_vertices] (caller's, may be NULL) gets each vertex's cluster; info may be NULL.
 * opts NULL: defaults. Deterministic for a given seed. */
int hfc_rigidity_from_colors(const hfc_rigidity_table *t, const float *rgb, size_t n_vertices,
                             const hfc_rigidity_albedo_opts *opts, float *s, int32_t *cluster_of,
                             hfc_rigidity_clusters *info);
/* The per-vertex albedo of a character: mesh->colors when present, else its texture sampled at
 * the per-vertex UVs (mesh->uvs, or the first corner's texcoord of each vertex). rgb
 * [3 n_vertices] is the caller's. HFC_EINVAL when the character has neither. */
int hfc_rigidity_vertex_albedo(const hfc_character *c, float *rgb);
/* hfc_rigidity_vertex_albedo + hfc_rigidity_from_colors, into c->rigidity (allocated or
 * overwritten; owned by c). */
int hfc_rigidity_from_albedo(hfc_character *c, const hfc_rigidity_table *t,
                             const hfc_rigidity_albedo_opts *opts, hfc_rigidity_clusters *info);

#endif
