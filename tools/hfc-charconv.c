/* hfc-charconv: convert a rigged character between file forms and print a summary.
 *
 * Readers and writers are tables keyed by file extension, so that new input kinds (MakeHuman
 * folders, BVH-rigged meshes...) are one row each. */
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "character/hfc_character.h"
#include "character/hfc_gltf.h"
#include "character/hfc_makehuman.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"

typedef struct loader {
  const char *ext; /* lower case, with the dot */
  const char *what;
  int (*read)(const char *path, hfc_character **out);
} loader;

typedef struct saver {
  const char *ext;
  const char *what;
  int (*write)(const char *path, const hfc_character *c);
} saver;

static const loader LOADERS[] = {
    {".glb", "binary glTF 2.0 (hifecap character or any skinned glTF)", hfc_gltf_read},
    {".gltf", "glTF 2.0 text with .bin / data: URIs", hfc_gltf_read},
};

static struct cmdline {
  const char *output;
  int info;
  const char *rig, *weights, *clothing;
  int no_expressions;
  double scale;
} cmd = {NULL, 0, "default", "reference", "none", 0, 0.1};

/* A MakeHuman asset folder (mesh/base.obj, rigs/...), with the rig options of the command line. */
static int read_makehuman(const char *dir, hfc_character **out) {
  hfc_makehuman_opts o;
  hfc_makehuman_opts_default(&o);
  HFC_FORWARD_IF_ERROR(hfc_makehuman_rig_from_name(cmd.rig, &o.rig));
  HFC_FORWARD_IF_ERROR(hfc_makehuman_weights_from_name(cmd.weights, &o.weights));
  HFC_FORWARD_IF_ERROR(hfc_makehuman_clothing_from_name(cmd.clothing, &o.clothing));
  o.expressions = !cmd.no_expressions;
  o.unit_scale = cmd.scale;
  return hfc_makehuman_load(dir, &o, out);
}

static const loader MAKEHUMAN = {"/", "MakeHuman asset folder (mesh/base.obj, rigs/*.mhskel)",
                                 read_makehuman};

static const saver SAVERS[] = {
    {".glb", "hifecap character, binary glTF 2.0 (one file)", hfc_gltf_write},
    {".gltf", "hifecap character, glTF 2.0 text + <stem>.bin", hfc_gltf_write},
};

static const char *ext_of(const char *path) {
  const char *slash = strrchr(path, '/');
  const char *dot = strrchr(slash ? slash + 1 : path, '.');
  return dot ? dot : "";
}

static const loader *find_loader(const char *path) {
  struct stat st;
  if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) return &MAKEHUMAN;
  for (size_t i = 0; i < sizeof LOADERS / sizeof LOADERS[0]; i++)
    if (!strcasecmp(ext_of(path), LOADERS[i].ext)) return &LOADERS[i];
  return NULL;
}

static const saver *find_saver(const char *path) {
  for (size_t i = 0; i < sizeof SAVERS / sizeof SAVERS[0]; i++)
    if (!strcasecmp(ext_of(path), SAVERS[i].ext)) return &SAVERS[i];
  return NULL;
}

static const hfc_opt OPTS[] = {{"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT",
                                "output character (.glb, or .gltf + .bin)", NULL, 0, 0},
                               {"info", 0, HFC_OPT_FLAG, &cmd.info, NULL,
                                "print a summary of the character on stdout", NULL, 0, 0},
                               {"rig", 0, HFC_OPT_STRING, &cmd.rig, "NAME",
                                "MakeHuman input: default, default_no_toes, cmu_mb or game_engine",
                                NULL, 0, 0},
                               {"weights", 0, HFC_OPT_STRING, &cmd.weights, "SRC",
                                "MakeHuman input: reference (from the default weights) or mpfb2",
                                NULL, 0, 0},
                               {"clothing", 0, HFC_OPT_STRING, &cmd.clothing, "KIND",
                                "MakeHuman input: none, skirt or tights", NULL, 0, 0},
                               {"no-expressions", 0, HFC_OPT_FLAG, &cmd.no_expressions, NULL,
                                "MakeHuman input: leave out the 34 expression blendshapes", NULL,
                                0, 0},
                               {"scale", 0, HFC_OPT_DOUBLE, &cmd.scale, "S",
                                "MakeHuman input: metres per MakeHuman unit (decimetres)", NULL,
                                1e-6, 1e6},
                               {0}};

static const hfc_tool TOOL = {
    "hfc-charconv",
    "convert a rigged character between file forms and print a summary",
    "hfc-charconv [options] IN [-o OUT] [--info]",
    "Reads IN by its extension (.glb, .gltf: a hifecap character file or any skinned glTF 2.0),\n"
    "or, when IN is a folder, as MakeHuman assets (--rig, --weights, --clothing),\n"
    "and writes OUT as a hifecap character file (docs/parts/character-file.md). A foreign glTF\n"
    "gets its skin's joints ordered parents first with one root, 3 free rotational DOFs per\n"
    "joint and renormalised weights. --info prints counts and bounds. At least one of -o and\n"
    "--info is needed. The input is validated completely, so a bad file never produces output.",
    "hfc-charconv CesiumMan.glb -o cesium.glb --info\n"
    "  hfc-charconv ../shared/data/makehuman --rig cmu_mb --clothing skirt -o actor.glb",
    OPTS,
    1,
    1};

static void print_info(const char *path, const hfc_character *c) {
  const hfc_mesh *m = c->mesh;
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  if (m->n_vertices) hfc_mesh_bounds(m, lo, hi);
  size_t ne = c->n_blendshapes ? c->blend_offsets[c->n_blendshapes] : 0;
  printf("file: %s\n", path);
  printf("name: %s\n", c->name);
  printf("vertices: %zu\n", m->n_vertices);
  printf("faces: %zu\n", m->n_faces);
  printf("corners: %zu\n", hfc_mesh_n_corners(m));
  printf("attributes:%s%s%s%s%s\n", m->normals ? " normals" : "", m->uvs ? " uvs" : "",
         m->texcoords ? " texcoords" : "", m->colors ? " colors" : "",
         c->rigidity ? " rigidity" : "");
  printf("joints: %zu\n", c->skeleton.n_joints);
  printf("root: %s\n", c->skeleton.n_joints ? c->skeleton.names[0] : "-");
  printf("dofs: %zu\n", c->skeleton.n_dofs);
  printf("influences: %zu\n", c->n_influences);
  if (c->texture)
    printf("texture: %dx%d, %d channels\n", c->texture->width, c->texture->height,
           c->texture->channels);
  else
    printf("texture: none\n");
  printf("graph_nodes: %zu\n", c->n_nodes);
  printf("landmarks: %zu\n", c->n_landmarks);
  printf("blendshapes: %zu (%zu deltas)\n", c->n_blendshapes, ne);
  printf("bounds: %.6g %.6g %.6g .. %.6g %.6g %.6g\n", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  const char *in = argv[argi];
  if (!cmd.output && !cmd.info) {
    hfc_error_set(HFC_EINVAL, "nothing to do: give -o OUT and / or --info");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  const saver *sv = NULL;
  if (cmd.output && !(sv = find_saver(cmd.output))) {
    hfc_error_set(HFC_EINVAL, "%s: unknown character format (expected .glb or .gltf)", cmd.output);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  const loader *ld = find_loader(in);
  if (!ld) {
    hfc_error_set(HFC_EINVAL,
                  "%s: unknown character format (expected .glb, .gltf or a MakeHuman folder)", in);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  hfc_character *c = NULL;
  HFC_CHECK_GOTO(rc, ld->read(in, &c), out);
  if (sv) {
    HFC_CHECK_GOTO(rc, sv->write(cmd.output, c), out);
    hfc_info("%s: %zu vertices, %zu joints", cmd.output, c->mesh->n_vertices, c->skeleton.n_joints);
  }
  if (cmd.info) print_info(in, c);
out:
  hfc_character_free(c);
  return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
}
