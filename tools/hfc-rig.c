/* hfc-rig: turn a template mesh into a tracking-ready character (issue 6).
 *
 * Steps: read the mesh (OBJ, PLY, or a glTF whose own skeleton can be reused); check it (a
 * non-manifold edge is refused, extra components are dropped with a warning); take a skeleton
 * definition (built-in template, JSON file, or the glTF's own) and fit it (joints file), project
 * joints inside the surface and centre them in their cross-sections; compute bone-heat skinning
 * weights; write the character file atomically. docs/rig.md has the details. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "character/hfc_character.h"
#include "character/hfc_gltf.h"
#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_log.h"
#include "io/hfc_meshio.h"
#include "rig/hfc_boneheat.h"
#include "rig/hfc_embgraph.h"
#include "rig/hfc_rig_landmarks.h"
#include "rig/hfc_rig_preview.h"
#include "rig/hfc_rigidity.h"
#include "rig/hfc_triangulate.h"
#include "io/hfc_studio.h"
#include "rig/hfc_rigmesh.h"
#include "rig/hfc_skeldef.h"
#include "rig/hfc_skelfit.h"

static struct cmdline {
  const char *output;
  const char *skeleton;
  const char *joints;
  const char *labels;
  const char *makehuman;
  const char *save_skeleton;
  const char *preview;
  int graph_nodes;
  int top_k;
  double heat;
  int no_refine;
  int no_visibility;
  double scale;
  const char *rigidity_table;
  int graph_slots;
  int no_graph, no_landmarks, no_albedo;
  const char *keypoints, *keypoints_subdir;
  int scan_frame;
} cmd = {NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0, 4, 1.0, 0, 0, 1.0, NULL, 4, 0, 0, 0,
         NULL, "keypoints", 0};

static const hfc_opt OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT.glb", "character file to write", NULL, 0, 0},
    {"skeleton", 's', HFC_OPT_STRING, &cmd.skeleton, "NAME|FILE.json",
     "body, cmu_mb, default, default_no_toes, game_engine, own (the glTF's) or a JSON file "
     "(default: own for a skinned glTF, else body)",
     NULL, 0, 0},
    {"joints", 'j', HFC_OPT_STRING, &cmd.joints, "FILE.json",
     "3D joint positions to fit the skeleton to (hifecap-joints JSON)", NULL, 0, 0},
    {"keypoints", 0, HFC_OPT_STRING, &cmd.keypoints, "STUDIO",
     "fit the skeleton to keypoints triangulated in this studio folder (e.g. the scan/ of "
     "hfc-synth)",
     NULL, 0, 0},
    {"keypoints-subdir", 0, HFC_OPT_STRING, &cmd.keypoints_subdir, "DIR",
     "OpenPose JSON folder inside STUDIO (keypoints; gt/keypoints for hfc-synth's)", NULL, 0, 0},
    {"scan-frame", 0, HFC_OPT_INT, &cmd.scan_frame, "N", "frame whose keypoints are used (0)",
     NULL, 0, 1000000000},
    {"labels", 0, HFC_OPT_STRING, &cmd.labels, "FILE",
     "per-vertex labels (one per line, one line per input vertex)", NULL, 0, 0},
    {"makehuman", 0, HFC_OPT_STRING, &cmd.makehuman, "DIR",
     "MakeHuman asset folder for the MakeHuman templates (default $HFC_DATA_DIR/makehuman)",
     NULL, 0, 0},
    {"scale", 0, HFC_OPT_DOUBLE, &cmd.scale, "S",
     "multiply the input positions by S first (0.1: MakeHuman's decimetres to metres)", NULL,
     1e-9, 1e9},
    {"top-k", 'k', HFC_OPT_INT, &cmd.top_k, "N", "skin influences kept per vertex (4)", NULL, 1,
     32},
    {"heat", 0, HFC_OPT_DOUBLE, &cmd.heat, "C", "bone-heat constant c in H = c / d^2 (1)", NULL,
     1e-6, 1e6},
    {"no-refine", 0, HFC_OPT_FLAG, &cmd.no_refine, NULL,
     "keep joint positions (no cross-section centring; outside joints are still projected)",
     NULL, 0, 0},
    {"no-visibility", 0, HFC_OPT_FLAG, &cmd.no_visibility, NULL,
     "nearest bone without the visibility test", NULL, 0, 0},
    {"graph-nodes", 0, HFC_OPT_INT, &cmd.graph_nodes, "K",
     "embedded graph nodes (0: one per 8 vertices)", NULL, 0, 1000000},
    {"graph-slots", 0, HFC_OPT_INT, &cmd.graph_slots, "N", "graph nodes per vertex (4)", NULL, 1,
     16},
    {"no-graph", 0, HFC_OPT_FLAG, &cmd.no_graph, NULL, "do not build the embedded graph", NULL, 0,
     0},
    {"no-landmarks", 0, HFC_OPT_FLAG, &cmd.no_landmarks, NULL, "do not attach the 27 landmarks",
     NULL, 0, 0},
    {"rigidity-table", 0, HFC_OPT_STRING, &cmd.rigidity_table, "FILE",
     "label -> rigidity overrides (\"label weight\" lines)", NULL, 0, 0},
    {"no-albedo-rigidity", 0, HFC_OPT_FLAG, &cmd.no_albedo, NULL,
     "without --labels, leave rigidity out instead of clustering the albedo", NULL, 0, 0},
    {"preview", 0, HFC_OPT_STRING, &cmd.preview, "PNG",
     "also write a picture of the weights, graph and skeleton", NULL, 0, 0},
    {"save-skeleton", 0, HFC_OPT_STRING, &cmd.save_skeleton, "FILE.json",
     "also write the fitted skeleton definition", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-rig",
    "rig a template mesh: fitted skeleton and bone-heat skinning weights",
    "hfc-rig MESH.(obj|ply|glb|gltf) [--skeleton NAME|FILE.json] [--joints FILE] -o OUT.glb",
    "Reads a template mesh and writes a hifecap character file (docs/formats.md) with a\n"
    "skeleton fitted to it and automatic skinning weights (bone heat: the cotangent\n"
    "Laplacian and nearest-visible-bone heat, one sparse Cholesky factorisation for all\n"
    "joints, top-k influences renormalised). The skeleton comes from a built-in template\n"
    "(body: 27 body DOFs + fingers; MakeHuman's cmu_mb, default, ...), a skeleton JSON file,\n"
    "or the input glTF's own skeleton (own). Joint positions come from --joints (a fitted\n"
    "template for the rest), or from the template itself. Joints outside the mesh are\n"
    "projected inside with a warning; joints are centred in the mesh cross-section\n"
    "perpendicular to their bone. A mesh with several components keeps the largest (warning);\n"
    "a non-manifold mesh is refused. docs/rig.md describes every step.",
    "hfc-rig actor.obj --skeleton body --joints actor_joints.json -o actor.glb\n"
    "  hfc-rig base.obj --scale 0.1 --skeleton cmu_mb --makehuman $HFC_DATA_DIR/makehuman -o mh.glb\n"
    "  hfc-rig CesiumMan.glb -o cesium_rigged.glb",
    OPTS,
    1,
    1};

static const char *ext_of(const char *path) {
  const char *slash = strrchr(path, '/');
  const char *dot = strrchr(slash ? slash + 1 : path, '.');
  return dot ? dot : "";
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The graph of the welded mesh on the character's (seam-split) vertices: vertex i takes the node
 * slots of its welded vertex wmap[i]. */
static int graph_to_character(const hfc_embgraph *g, const uint32_t *wmap, hfc_character *c) {
  size_t nn = g->n_nodes, ne = g->edge_offsets[nn], nv = c->mesh->n_vertices,
         S = g->n_vertex_nodes;
  HFC_NEW_ARRAY(c->graph_nodes, 3 * nn);
  HFC_NEW_ARRAY(c->graph_radius, nn);
  HFC_NEW_ARRAY(c->graph_edge_offsets, nn + 1);
  HFC_NEW_ARRAY(c->graph_edges, ne + 1);
  HFC_NEW_ARRAY(c->vertex_nodes, nv * S);
  HFC_NEW_ARRAY(c->vertex_node_weights, nv * S);
  if (!c->graph_nodes || !c->graph_radius || !c->graph_edge_offsets || !c->graph_edges ||
      !c->vertex_nodes || !c->vertex_node_weights)
    return HFC_ENOMEM;
  c->n_nodes = nn;
  c->n_vertex_nodes = S;
  memcpy(c->graph_nodes, g->nodes, 3 * nn * sizeof *g->nodes);
  memcpy(c->graph_radius, g->radius, nn * sizeof *g->radius);
  memcpy(c->graph_edge_offsets, g->edge_offsets, (nn + 1) * sizeof *g->edge_offsets);
  memcpy(c->graph_edges, g->edges, ne * sizeof *g->edges);
  for (size_t i = 0; i < nv; i++) {
    memcpy(c->vertex_nodes + i * S, g->vertex_nodes + (size_t)wmap[i] * S,
           S * sizeof *g->vertex_nodes);
    memcpy(c->vertex_node_weights + i * S, g->vertex_weights + (size_t)wmap[i] * S,
           S * sizeof *g->vertex_weights);
  }
  return HFC_OK;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  const char *in = argv[argi];
  if (!cmd.output) {
    hfc_error_set(HFC_EINVAL, "no output: give -o OUT.glb");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  if (strcasecmp(ext_of(cmd.output), ".glb") && strcasecmp(ext_of(cmd.output), ".gltf")) {
    hfc_error_set(HFC_EINVAL, "%s: the character file must end in .glb or .gltf", cmd.output);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  if (cmd.joints && cmd.keypoints) {
    hfc_error_set(HFC_EINVAL, "give --joints or --keypoints, not both");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  double t_start = now_s();
  int status = 1;
  hfc_character *src = NULL, *ch = NULL;
  hfc_mesh *mesh = NULL, *kept = NULL;
  uint32_t *vmap = NULL;
  hfc_skeldef *def = NULL;
  hfc_joint_positions *jp = NULL;
  double *tails = NULL;
  hfc_bone *bones = NULL;
  hfc_skeleton sk = {0};
  int32_t *sj = NULL, *wj = NULL;
  float *sw = NULL, *ww = NULL;
  hfc_mesh *welded = NULL;
  uint32_t *wmap = NULL;
  hfc_rigidity_table *rtab = NULL;
  float *labels_s = NULL;
  hfc_embgraph *graph = NULL;
  char mhdir[4096];

  /* 1. The mesh. */
  int is_gltf = !strcasecmp(ext_of(in), ".glb") || !strcasecmp(ext_of(in), ".gltf");
  if (is_gltf) {
    if (hfc_gltf_read(in, &src) < 0) goto out;
    if (hfc_mesh_clone(src->mesh, &mesh) < 0) goto out;
  } else {
    if (hfc_mesh_read(in, &mesh) < 0) goto out;
  }
  if (hfc_mesh_validate(mesh, in) < 0) goto out;
  if (cmd.scale != 1.0)
    for (size_t i = 0; i < 3 * mesh->n_vertices; i++)
      mesh->positions[i] = (float)(mesh->positions[i] * cmd.scale);
  if (mesh->n_faces == 0) {
    hfc_error_set(HFC_EFORMAT, "%s: no faces: hfc-rig needs a surface mesh", in);
    goto out;
  }
  size_t n_input_vertices = mesh->n_vertices;
  if (hfc_rigidity_table_default(&rtab) < 0) goto out;
  if (cmd.rigidity_table && hfc_rigidity_table_read(rtab, cmd.rigidity_table) < 0) goto out;
  if (cmd.labels) {
    HFC_NEW_ARRAY(labels_s, n_input_vertices);
    if (!labels_s) goto out;
    if (hfc_rigidity_labels_read(rtab, cmd.labels, n_input_vertices, labels_s) < 0) goto out;
  }
  /* Seams (vertices split for UVs or normals) are welded for the checks and the weights; the
   * character keeps the input's vertices, each taking the weights of its welded vertex. */
  if (hfc_rigmesh_weld(mesh, &welded, &wmap) < 0) goto out;
  hfc_rigmesh_report mr;
  if (hfc_rigmesh_analyse(welded, &mr) < 0) goto out;
  if (mr.n_nonmanifold_edges) {
    hfc_error_set(HFC_EFORMAT,
                  "%s: not a manifold: %zu edges are shared by more than two faces (edge %u-%u "
                  "by %zu)",
                  in, mr.n_nonmanifold_edges, mr.nonmanifold_edge[0], mr.nonmanifold_edge[1],
                  mr.nonmanifold_faces);
    goto out;
  }
  if (mr.n_components > 1 || mr.n_unused_vertices) {
    if (mr.n_components > 1)
      hfc_warn("%s: %zu components: keeping the largest (%zu of %zu welded vertices)", in,
               mr.n_components, mr.largest_vertices, welded->n_vertices);
    else
      hfc_warn("%s: dropping %zu vertices that are in no face", in, mr.n_unused_vertices);
    hfc_mesh *w2 = NULL;
    uint32_t *w2map = NULL;
    if (hfc_rigmesh_largest_component(welded, &w2, &w2map) < 0) goto out;
    uint8_t *inw = hfc_calloc_array(welded->n_vertices + 1, 1);
    uint8_t *keep = hfc_calloc_array(mesh->n_faces + 1, 1);
    if (inw && keep) {
      for (size_t k = 0; k < w2->n_vertices; k++) inw[w2map[k]] = 1;
      for (size_t f = 0; f < mesh->n_faces; f++)
        keep[f] = inw[wmap[mesh->face_vertices[mesh->face_offsets[f]]]];
    }
    int erc = inw && keep ? hfc_mesh_extract_faces(mesh, keep, &kept, &vmap) : HFC_ENOMEM;
    free(inw);
    free(keep);
    free(w2map);
    hfc_mesh_free(w2);
    if (erc < 0) goto out;
    hfc_mesh_free(mesh);
    mesh = kept;
    kept = NULL;
    hfc_mesh_free(welded);
    welded = NULL;
    free(wmap);
    wmap = NULL;
    if (hfc_rigmesh_weld(mesh, &welded, &wmap) < 0) goto out;
    if (hfc_rigmesh_analyse(welded, &mr) < 0) goto out;
  }
  if (mr.n_boundary_edges)
    hfc_warn("%s: %zu boundary edges (holes): inside tests may be unreliable near them", in,
             mr.n_boundary_edges);

  /* 2. The skeleton definition. */
  const char *skel = cmd.skeleton ? cmd.skeleton : (src ? "own" : "body");
  const char *mh = cmd.makehuman;
  if (!mh && getenv("HFC_DATA_DIR")) {
    snprintf(mhdir, sizeof mhdir, "%s/makehuman", getenv("HFC_DATA_DIR"));
    mh = mhdir;
  }
  if (!strcmp(skel, "own")) {
    if (!src) {
      hfc_error_set(HFC_EINVAL, "%s: --skeleton own needs a skinned glTF input", in);
      goto out;
    }
    if (hfc_skeldef_from_skeleton(&src->skeleton, NULL, src->name, &def) < 0) goto out;
  } else if (hfc_skeldef_is_builtin(skel)) {
    if (hfc_skeldef_builtin(skel, mh, &def) < 0) goto out;
  } else {
    if (hfc_skeldef_read(skel, &def) < 0) goto out;
  }

  /* 3. Fitting and refinement. */
  double t_fit = now_s();
  hfc_skelfit_opts fo;
  hfc_skelfit_opts_default(&fo);
  fo.refine = !cmd.no_refine && (cmd.joints || cmd.keypoints);
  hfc_skelfit_report fr = {0};
  if (cmd.joints && hfc_joint_positions_read(cmd.joints, &jp) < 0) goto out;
  if (cmd.keypoints) {
    hfc_studio *studio = NULL;
    hfc_tri_point pts[HFC_TRI_N_POINTS];
    double X[3 * HFC_TRI_N_POINTS], conf[HFC_TRI_N_POINTS];
    if (hfc_studio_open(cmd.keypoints, &studio) < 0) goto out;
    int trc = hfc_tri_frame(studio, cmd.keypoints_subdir, cmd.scan_frame, NULL, pts);
    hfc_studio_free(studio);
    if (trc < 0) goto out;
    for (int k = 0; k < HFC_TRI_N_POINTS; k++) {
      memcpy(X + 3 * k, pts[k].X, sizeof pts[k].X);
      conf[k] = pts[k].n_inliers ? pts[k].confidence : 0.0;
    }
    if (hfc_skelfit_joints_from_keypoints(def, X, conf, &jp) < 0) goto out;
    hfc_info("%zu joints from the triangulated keypoints of %s", jp->n, cmd.keypoints);
  }
  if (hfc_skelfit_fit(def, jp, cmd.joints ? cmd.joints : (cmd.keypoints ? cmd.keypoints : skel), &fo, &fr) < 0) goto out;
  if (hfc_skelfit_refine(def, welded, &fo, &fr) < 0) goto out;
  if (cmd.save_skeleton && hfc_skeldef_write(cmd.save_skeleton, def) < 0) goto out;
  if (hfc_skeldef_to_skeleton(def, skel, &sk, &tails) < 0) goto out;
  t_fit = now_s() - t_fit;

  /* 4. Bone heat. */
  double t_heat = now_s();
  size_t nb = 0, K = 0;
  if (hfc_boneheat_bones(&sk, tails, welded, &bones, &nb) < 0) goto out;
  hfc_boneheat_opts bo;
  hfc_boneheat_opts_default(&bo);
  bo.top_k = cmd.top_k;
  bo.heat = cmd.heat;
  bo.visibility = !cmd.no_visibility;
  hfc_boneheat_stats st;
  if (hfc_boneheat_weights(welded, bones, nb, sk.n_joints, &bo, &K, &wj, &ww, &st) < 0) goto out;
  sj = hfc_malloc_array(mesh->n_vertices * K, sizeof *sj);
  sw = hfc_malloc_array(mesh->n_vertices * K, sizeof *sw);
  if (!sj || !sw) goto out;
  for (size_t i = 0; i < mesh->n_vertices; i++) {
    memcpy(sj + i * K, wj + (size_t)wmap[i] * K, K * sizeof *sj);
    memcpy(sw + i * K, ww + (size_t)wmap[i] * K, K * sizeof *sw);
  }
  t_heat = now_s() - t_heat;
  if (st.n_invisible)
    hfc_info("%zu of %zu vertices see no bone; their weights diffuse from their neighbours",
             st.n_invisible, st.n_vertices);

  /* 5. The character. */
  if (hfc_character_create(&ch) < 0) goto out;
  {
    const char *base = strrchr(cmd.output, '/');
    base = base ? base + 1 : cmd.output;
    size_t n = strcspn(base, ".");
    if (n >= sizeof ch->name) n = sizeof ch->name - 1;
    memcpy(ch->name, base, n);
    ch->name[n] = 0;
  }
  ch->mesh = mesh;
  mesh = NULL;
  if (src && src->texture) {
    ch->texture = src->texture;
    src->texture = NULL;
  }
  ch->skeleton = sk;
  memset(&sk, 0, sizeof sk);
  ch->n_influences = K;
  ch->skin_joints = sj;
  ch->skin_weights = sw;
  sj = NULL;
  sw = NULL;
  double t_extra = now_s();
  if (labels_s) {
    HFC_NEW_ARRAY(ch->rigidity, ch->mesh->n_vertices);
    if (!ch->rigidity) goto out;
    for (size_t i = 0; i < ch->mesh->n_vertices; i++)
      ch->rigidity[i] = labels_s[vmap ? vmap[i] : i];
  } else if (!cmd.no_albedo && (ch->mesh->colors || ch->texture)) {
    hfc_rigidity_clusters info;
    if (hfc_rigidity_from_albedo(ch, rtab, NULL, &info) < 0) goto out;
    hfc_info("rigidity from the albedo: %d colour clusters", info.n_clusters);
  }
  if (!cmd.no_graph) {
    hfc_embgraph_opts go;
    hfc_embgraph_opts_default(&go);
    go.n_nodes = (size_t)cmd.graph_nodes;
    go.n_vertex_nodes = (size_t)cmd.graph_slots;
    if (hfc_embgraph_opts_check(&go, welded->n_vertices) < 0) goto out;
    if (hfc_embgraph_build(welded, &go, in, &graph) < 0) goto out;
    if (graph_to_character(graph, wmap, ch) < 0) goto out;
  }
  if (!cmd.no_landmarks && hfc_rig_landmarks_attach(ch, NULL, in) < 0) {
    hfc_warn("%s; the character has no landmarks", hfc_error_message());
    hfc_error_clear();
  }
  t_extra = now_s() - t_extra;
  if (hfc_character_validate(ch, cmd.output) < 0) goto out;
  if (cmd.preview && hfc_rig_preview_write(cmd.preview, ch, NULL) < 0) goto out;
  if (hfc_gltf_write(cmd.output, ch) < 0) goto out;
  hfc_info("%s: %zu vertices, %zu joints (%zu dofs), %zu influences; %zu joints given, %zu "
           "placed, %zu projected inside, %zu centred; %zu graph nodes, %zu landmarks; fit %.2f "
           "s, weights %.2f s, graph/rigidity/landmarks %.2f s, total %.2f s",
           cmd.output, ch->mesh->n_vertices, ch->skeleton.n_joints, ch->skeleton.n_dofs, K,
           fr.n_given, fr.n_placed, fr.n_outside, fr.n_refined, ch->n_nodes, ch->n_landmarks,
           t_fit, t_heat, t_extra, now_s() - t_start);
  status = 0;
out:
  if (status) hfc_cli_fail(&TOOL);
  hfc_character_free(src);
  hfc_character_free(ch);
  hfc_mesh_free(mesh);
  hfc_mesh_free(kept);
  free(vmap);
  hfc_skeldef_free(def);
  hfc_joint_positions_free(jp);
  free(tails);
  free(bones);
  hfc_skeleton_clear(&sk);
  free(sj);
  free(sw);
  free(wj);
  free(ww);
  hfc_mesh_free(welded);
  free(wmap);
  hfc_rigidity_table_free(rtab);
  free(labels_s);
  hfc_embgraph_free(graph);
  return status;
}
