/* hfc-lightfit: fit each studio camera's 27 SH lighting coefficients (METHOD.md section 5,
 * stage 3) from posed, coloured meshes and the recorded images. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "character/hfc_character.h"
#include "character/hfc_character_eval.h"
#include "character/hfc_gltf.h"
#include "character/hfc_params_io.h"
#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_image.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "geom/hfc_camera.h"
#include "geom/hfc_mesh.h"
#include "io/hfc_studio.h"
#include "io/hfc_image_io.h"
#include "io/hfc_meshio.h"
#include "render/hfc_lightfit.h"
#include "render/hfc_raster.h"
#include "render/hfc_render.h"
#include "render/hfc_sh.h"

static struct cmdline {
  const char *studio, *masks, *meshes, *frames, *output;
  int samples, seed, edge, iterations, ssaa;
  double huber;
  const char *albedo, *character, *params, *compare;
} cmd = {NULL, "masks", "gt/meshes/%06d.ply", NULL, NULL, 2000, 1, 2, 10, 1, 1.345, NULL, NULL,
         "gt/params/%06d.json", NULL};

static const hfc_opt OPTS[] = {
    {"studio", 0, HFC_OPT_STRING, &cmd.studio, "DIR",
     "studio folder: DIR/calib (COLMAP text or binary model, image NAME = camXX/..., or EasyMocap intri/extri.yml) and "
     "DIR/images/camXX/NNNNNN.png; required",
     NULL, 0, 0},
    {"masks", 0, HFC_OPT_STRING, &cmd.masks, "SUBDIR",
     "mask folder inside DIR, SUBDIR/camXX/NNNNNN.png (default masks; gt/masks for synthetic "
     "studios)",
     NULL, 0, 0},
    {"meshes", 0, HFC_OPT_STRING, &cmd.meshes, "PATTERN",
     "posed mesh per frame, one integer field, relative to DIR unless absolute; per-vertex "
     "colour = albedo (default gt/meshes/%06d.ply)",
     NULL, 0, 0},
    {"albedo", 0, HFC_OPT_STRING, &cmd.albedo, "IMAGE",
     "albedo texture (relative to DIR unless absolute), sampled with the meshes' texture "
     "coordinates, instead of vertex colours (synthetic studios: gt/albedo.png)",
     NULL, 0, 0},
    {"character", 0, HFC_OPT_STRING, &cmd.character, "FILE",
     "pose this character (.glb, relative to DIR unless absolute) with --params per frame "
     "instead of reading --meshes; its texture is the albedo unless --albedo is given",
     NULL, 0, 0},
    {"params", 0, HFC_OPT_STRING, &cmd.params, "PATTERN",
     "per-frame character parameters (JSON: theta, alpha, t, beta) for --character "
     "(default gt/params/%06d.json)",
     NULL, 0, 0},
    {"compare", 0, HFC_OPT_STRING, &cmd.compare, "LIGHTING",
     "also report, per camera, the coefficients' relative L2 error against this lighting file "
     "and the RMS residual ratio fitted / given on the same pixels (synthetic studios: "
     "gt/lighting.txt)",
     NULL, 0, 0},
    {"frames", 0, HFC_OPT_STRING, &cmd.frames, "LIST",
     "frames to use: comma-separated numbers and inclusive ranges, e.g. 0-9,20,30-39; required",
     NULL, 0, 0},
    {"samples", 0, HFC_OPT_INT, &cmd.samples, "N",
     "foreground pixels drawn per image (default 2000)", NULL, 1, 100000000},
    {"edge", 0, HFC_OPT_INT, &cmd.edge, "PX",
     "distance in pixels kept from the mask's and the render's silhouettes (default 2)", NULL, 0,
     100},
    {"ssaa", 0, HFC_OPT_INT, &cmd.ssaa, "N",
     "model each pixel as the mean of N x N subsamples, as an anti-aliased render or a "
     "camera's pixel area integrates (default 1; hfc-synth renders with 3)",
     NULL, 1, 16},
    {"iterations", 0, HFC_OPT_INT, &cmd.iterations, "N", "Huber IRLS iterations (default 10)",
     NULL, 0, 1000},
    {"huber", 0, HFC_OPT_DOUBLE, &cmd.huber, "K",
     "Huber threshold in robust standard deviations (default 1.345)", NULL, 0.01, 100},
    {"seed", 0, HFC_OPT_INT, &cmd.seed, "S", "pixel-sampling seed (default 1)", NULL, 0,
     2147483647},
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT",
     "lighting file to write (docs/formats.md: one line per camera_id, 27 numbers); required",
     NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-lightfit",
    "fit per-camera spherical-harmonics lighting from posed coloured meshes",
    "hfc-lightfit --studio DIR --frames LIST [options] -o lighting.txt",
    "For every camera of DIR/calib and every listed frame, renders the frame's mesh into the\n"
    "camera, samples foreground pixels (inside the mask, covered by the mesh, at least --edge\n"
    "pixels from either silhouette) and fits colour = albedo * shade(world normal) per channel\n"
    "by Huber-weighted least squares: 9 coefficients per channel, 27 per camera. Cameras must\n"
    "be undistorted (PINHOLE or zero distortion). The output has one line per COLMAP\n"
    "camera_id; images named camXX/... that share a camera_id are one studio camera (the first\n"
    "image's pose is used). The albedo comes from the meshes' vertex colours, from --albedo\n"
    "with their texture coordinates, or, with --character, from the character's texture.",
    "hfc-lightfit --studio studio --masks gt/masks --meshes gt/meshes/%06d.ply "
    "--albedo gt/albedo.png --frames 0-9 -o lighting.txt\n"
    "  hfc-lightfit --studio studio --masks gt/masks --character gt/character.glb "
    "--params gt/params/%06d.json --frames 0-9 -o lighting.txt",
    OPTS,
    0,
    0};

/* Parses "0-9,20,30-39" into a new array (caller frees). */
static int parse_frames(const char *s, int64_t **out, size_t *n_out) {
  *out = NULL;
  *n_out = 0;
  size_t cap = 0, n = 0;
  int64_t *v = NULL;
  const char *p = s;
  int rc = 0;
  while (1) {
    char *e;
    long long a = strtoll(p, &e, 10), b;
    if (e == p || a < 0) HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "--frames '%s': bad frame list", s);
    p = e;
    b = a;
    if (*p == '-') {
      const char *q = p + 1;
      b = strtoll(q, &e, 10);
      if (e == q || b < a)
        HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "--frames '%s': bad range", s);
      p = e;
    }
    if (b - a > 10000000 || n + (size_t)(b - a + 1) > 10000000)
      HFC_FAIL_GOTO(rc, fail, HFC_ERANGE, "--frames '%s': too many frames", s);
    for (long long f = a; f <= b; f++) {
      if (n == cap) {
        size_t nc = cap ? 2 * cap : 16;
        int64_t *q = hfc_realloc_array(v, nc, sizeof *q);
        if (!q) {
          rc = HFC_ENOMEM;
          goto fail;
        }
        v = q;
        cap = nc;
      }
      v[n++] = f;
    }
    if (*p == '\0') break;
    if (*p != ',') HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "--frames '%s': bad frame list", s);
    p++;
  }
  *out = v;
  *n_out = n;
  return 0;
fail:
  free(v);
  return rc;
}

/* rel inside the studio folder, or rel itself when absolute. */
static int studio_path(char *buf, size_t cap, const char *rel) {
  if (rel[0] == '/') {
    HFC_RETURN_ERROR_IF(strlen(rel) >= cap, HFC_EINVAL, "%s: path too long", rel);
    memcpy(buf, rel, strlen(rel) + 1);
    return 0;
  }
  return hfc_path_join(buf, cap, cmd.studio, rel);
}

typedef struct view {
  uint32_t camera_id;
  char folder[256];
  hfc_raster_camera cam;
  int width, height;
  hfc_lightfit *fit;
} view;

/* Texture coordinates per triangle corner of a triangle mesh from its corner stream, or NULL
 * (caller frees) when it has per-vertex uvs instead. */
static int corner_uvs(const hfc_mesh *m, const char *label, float **out) {
  *out = NULL;
  if (m->uvs) return 0;
  if (!m->face_texcoords) return hfc_error_set(HFC_EINVAL, "%s: mesh has no texture coordinates (needed with a texture albedo)", label);
  float *uv = hfc_malloc_array(m->n_faces, 6 * sizeof(float));
  if (!uv) return HFC_ENOMEM;
  for (size_t c = 0; c < 3 * m->n_faces; c++) {
    uint32_t k = m->face_texcoords[c];
    if (k == HFC_MESH_NONE) {
      free(uv);
      return hfc_error_set(HFC_EINVAL, "%s: face %zu corner without a texture coordinate", label, c / 3);
    }
    uv[2 * c] = m->texcoords[2 * (size_t)k];
    uv[2 * c + 1] = m->texcoords[2 * (size_t)k + 1];
  }
  *out = uv;
  return 0;
}

/* Reads a frame's mesh as a triangle mesh with normals and colours (or texture coordinates when
 * the albedo is a texture). */
static int load_mesh(const char *path, int textured, hfc_mesh **out, float **normals) {
  *out = NULL;
  *normals = NULL;
  hfc_mesh *m = NULL, *t = NULL;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_mesh_read(path, &m), fail);
  if (!textured && !m->colors)
    HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: mesh has no vertex colours (albedo; or give --albedo)", path);
  if (m->n_faces == 0) HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: mesh has no faces", path);
  int all_tri = 1;
  for (size_t f = 0; f < m->n_faces; f++) all_tri = all_tri && hfc_mesh_face_size(m, f) == 3;
  if (!all_tri) {
    HFC_CHECK_GOTO(rc, hfc_mesh_triangulate(m, &t), fail);
    hfc_mesh_free(m);
    m = t;
    t = NULL;
  }
  hfc_raster_mesh rm = {m->n_vertices, m->positions, NULL, m->n_faces, m->face_vertices,
                        NULL, NULL, NULL};
  HFC_CHECK_GOTO(rc, hfc_raster_mesh_check(&rm, path), fail);
  float *n = hfc_malloc_array(m->n_vertices, 3 * sizeof(float));
  if (!n) HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", path);
  if (m->normals) {
    /* the file's normals, unless they are unusable (zero) */
    memcpy(n, m->normals, m->n_vertices * 3 * sizeof(float));
  } else if ((rc = hfc_raster_vertex_normals(&rm, n)) < 0) {
    free(n);
    goto fail;
  }
  *out = m;
  *normals = n;
  return 0;
fail:
  hfc_mesh_free(m);
  hfc_mesh_free(t);
  return rc;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  if (!cmd.studio || !cmd.output || !cmd.frames) {
    hfc_error_set(HFC_EINVAL, "--studio, --frames and -o OUT are required");
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  int64_t *frames = NULL;
  size_t n_frames = 0;
  rc = parse_frames(cmd.frames, &frames, &n_frames);
  if (rc < 0) return hfc_cli_exit(&TOOL, rc);
  if (hfc_path_template_fields(cmd.meshes) != 1) {
    if (hfc_error_code() == HFC_OK)
      hfc_error_set(HFC_EINVAL, "--meshes '%s': needs exactly one integer field (%%06d)",
                    cmd.meshes);
    free(frames);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  hfc_studio *studio = NULL;
  view *views = NULL;
  size_t n_views = 0;
  hfc_raster *r = NULL;
  if (cmd.character && hfc_path_template_fields(cmd.params) != 1) {
    if (hfc_error_code() == HFC_OK)
      hfc_error_set(HFC_EINVAL, "--params '%s': needs exactly one integer field (%%06d)",
                    cmd.params);
    free(frames);
    return hfc_cli_exit(&TOOL, HFC_EINVAL);
  }
  hfc_mesh *mesh = NULL, *ch_tri = NULL;
  float *normals = NULL, *cuv = NULL;
  double *normals_d = NULL;
  hfc_image *texture = NULL;
  hfc_character *ch = NULL;
  hfc_character_eval *ev = NULL;
  hfc_image *img = NULL, *mask = NULL;
  hfc_sh_lighting *light = NULL, *truth = NULL;
  char path[4096], mpath[4096], tmp[4096];
  HFC_CHECK_GOTO(rc, hfc_studio_open(cmd.studio, &studio), out);
  HFC_NEW_ZEROED(views, studio->n_cameras);
  if (!views) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < studio->n_cameras; i++) {
    const hfc_studio_camera *c = &studio->cameras[i];
    view *v = &views[n_views];
    snprintf(tmp, sizeof tmp, "%s/calib: camera %u (%s)", cmd.studio, c->camera_id, c->name);
    HFC_CHECK_GOTO(rc, hfc_raster_camera_from_intrinsics(&c->K, c->R, c->t,
                                                         HFC_RASTER_ZNEAR_DEFAULT, tmp, &v->cam),
                   out);
    v->camera_id = c->camera_id;
    v->width = c->width;
    v->height = c->height;
    snprintf(v->folder, sizeof v->folder, "%s", c->name);
    HFC_CHECK_GOTO(rc, hfc_lightfit_create(&v->fit), out);
    n_views++;
  }
  hfc_render_albedo alb = {NULL, NULL, NULL, HFC_TEX_CLAMP};
  if (cmd.albedo) {
    HFC_CHECK_GOTO(rc, studio_path(path, sizeof path, cmd.albedo), out);
    HFC_CHECK_GOTO(rc, hfc_image_read(path, &texture), out);
    alb.texture = texture;
  }
  if (cmd.character) {
    HFC_CHECK_GOTO(rc, studio_path(path, sizeof path, cmd.character), out);
    HFC_CHECK_GOTO(rc, hfc_gltf_read(path, &ch), out);
    /* Fan triangulation keeps the vertex order, so the evaluator's vertices index it. */
    HFC_CHECK_GOTO(rc, hfc_mesh_triangulate(ch->mesh, &ch_tri), out);
    HFC_CHECK_GOTO(rc, hfc_character_eval_create(ch, NULL, &ev), out);
    if (!alb.texture) {
      if (!ch->texture)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: character has no texture; give --albedo", path);
      alb.texture = ch->texture;
    }
    HFC_CHECK_GOTO(rc, corner_uvs(ch_tri, path, &cuv), out);
    HFC_NEW_ARRAY(normals, 3 * ch->mesh->n_vertices);
    HFC_NEW_ARRAY(normals_d, 3 * ch->mesh->n_vertices);
    if (!normals || !normals_d) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  }
  for (size_t fi = 0; fi < n_frames; fi++) {
    int64_t fr = frames[fi];
    hfc_raster_mesh rm;
    HFC_CHECK_GOTO(rc, hfc_path_format(tmp, sizeof tmp, cmd.character ? cmd.params : cmd.meshes,
                                       &fr, 1),
                   out);
    HFC_CHECK_GOTO(rc, studio_path(path, sizeof path, tmp), out);
    if (cmd.character) {
      hfc_params_frame pf;
      HFC_CHECK_GOTO(rc, hfc_params_read(path, ch->skeleton.n_dofs, ch->n_blendshapes, &pf), out);
      hfc_character_params cp = hfc_params_frame_view(&pf);
      rc = hfc_character_eval_run(ev, &cp, NULL, NULL);
      hfc_params_frame_clear(&pf);
      if (rc < 0) goto out;
      hfc_character_eval_normals(ev, normals_d);
      for (size_t k = 0; k < 3 * ch->mesh->n_vertices; k++) normals[k] = (float)normals_d[k];
      rm = (hfc_raster_mesh){ch_tri->n_vertices, NULL, hfc_character_eval_vertices(ev),
                             ch_tri->n_faces, ch_tri->face_vertices, normals, ch_tri->uvs, cuv};
    } else {
      hfc_mesh_free(mesh);
      free(normals);
      free(cuv);
      mesh = NULL;
      normals = NULL;
      cuv = NULL;
      HFC_CHECK_GOTO(rc, load_mesh(path, alb.texture != NULL, &mesh, &normals), out);
      if (alb.texture) HFC_CHECK_GOTO(rc, corner_uvs(mesh, path, &cuv), out);
      rm = (hfc_raster_mesh){mesh->n_vertices, mesh->positions, NULL, mesh->n_faces,
                             mesh->face_vertices, normals, alb.texture ? mesh->uvs : NULL, cuv};
      alb.colors = alb.texture ? NULL : mesh->colors;
    }
    char mesh_path[4096];
    snprintf(mesh_path, sizeof mesh_path, "%s", path);
    for (size_t vi = 0; vi < n_views; vi++) {
      view *v = &views[vi];
      char rel[512];
      snprintf(rel, sizeof rel, "images/%s/%06lld.png", v->folder, (long long)fr);
      HFC_CHECK_GOTO(rc, hfc_path_join(path, sizeof path, cmd.studio, rel), out);
      snprintf(rel, sizeof rel, "%s/%s/%06lld.png", cmd.masks, v->folder, (long long)fr);
      HFC_CHECK_GOTO(rc, hfc_path_join(mpath, sizeof mpath, cmd.studio, rel), out);
      hfc_image_free(img);
      hfc_image_free(mask);
      img = mask = NULL;
      HFC_CHECK_GOTO(rc, hfc_image_read(path, &img), out);
      HFC_CHECK_GOTO(rc, hfc_image_read(mpath, &mask), out);
      if (img->width != v->width || img->height != v->height)
        HFC_FAIL_GOTO(rc, out, HFC_EMISMATCH, "%s: image is %dx%d, camera %u is %dx%d", path,
                      img->width, img->height, v->camera_id, v->width, v->height);
      if (img->channels < 3)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: %d channels, expected RGB", path, img->channels);
      HFC_CHECK_GOTO(rc, hfc_image_check_same_size(mask, mpath, img, path), out);
      int ss = cmd.ssaa;
      if (!r || hfc_raster_width(r) != ss * v->width || hfc_raster_height(r) != ss * v->height) {
        hfc_raster_free(r);
        r = NULL;
        HFC_CHECK_GOTO(rc, hfc_raster_create(ss * v->width, ss * v->height, &r), out);
      }
      hfc_raster_camera scam = v->cam;
      if (ss > 1) scam = hfc_raster_camera_scaled(&v->cam, ss);
      HFC_CHECK_GOTO(rc, hfc_raster_draw(r, &rm, &scam, mesh_path), out);
      hfc_lightfit_view_opts vo;
      vo.n_samples = cmd.samples;
      vo.edge_margin = cmd.edge;
      vo.ssaa = ss;
      vo.seed = ((uint64_t)(uint32_t)cmd.seed << 32) ^ ((uint64_t)v->camera_id << 20) ^ (uint64_t)fr;
      HFC_CHECK_GOTO(rc, hfc_lightfit_add_view(v->fit, r, &rm, &alb, img, mask, &vo, path, NULL),
                     out);
    }
  }
  HFC_CHECK_GOTO(rc, hfc_sh_lighting_create(n_views, &light), out);
  hfc_lightfit_opts lo = hfc_lightfit_opts_default();
  lo.iterations = cmd.iterations;
  lo.huber_k = cmd.huber;
  hfc_lightfit_stats *st = NULL;
  HFC_NEW_ZEROED(st, n_views);
  if (!st) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t vi = 0; vi < n_views; vi++) {
    snprintf(tmp, sizeof tmp, "camera %u (%s)", views[vi].camera_id, views[vi].folder);
    light->camera_ids[vi] = views[vi].camera_id;
    rc = hfc_lightfit_solve(views[vi].fit, &lo, tmp, light->coeffs + 27 * vi, &st[vi]);
    if (rc < 0) {
      free(st);
      goto out;
    }
  }
  if (cmd.compare) {
    HFC_CHECK_GOTO(rc, studio_path(path, sizeof path, cmd.compare), cmp_fail);
    HFC_CHECK_GOTO(rc, hfc_sh_lighting_read(path, &truth), cmp_fail);
    for (size_t vi = 0; vi < n_views; vi++) {
      const double *ref = NULL;
      for (size_t k = 0; k < truth->n_cameras; k++)
        if (truth->camera_ids[k] == views[vi].camera_id) ref = truth->coeffs + 27 * k;
      if (!ref)
        HFC_FAIL_GOTO(rc, cmp_fail, HFC_EINVAL, "%s: no lighting for camera %u", path,
                      views[vi].camera_id);
      const double *fit = light->coeffs + 27 * vi;
      double num = 0, den = 0, rms_fit[3], rms_ref[3];
      for (int k = 0; k < 27; k++) {
        num += (fit[k] - ref[k]) * (fit[k] - ref[k]);
        den += ref[k] * ref[k];
      }
      HFC_CHECK_GOTO(rc, hfc_lightfit_rms(views[vi].fit, fit, rms_fit), cmp_fail);
      HFC_CHECK_GOTO(rc, hfc_lightfit_rms(views[vi].fit, ref, rms_ref), cmp_fail);
      double a = rms_fit[0] * rms_fit[0] + rms_fit[1] * rms_fit[1] + rms_fit[2] * rms_fit[2];
      double b = rms_ref[0] * rms_ref[0] + rms_ref[1] * rms_ref[1] + rms_ref[2] * rms_ref[2];
      /* stdout, one line per camera, so that scripts and tests can read it */
      printf("camera %u (%s): coefficient_error %.6f rms_fit %.6f rms_given %.6f rms_ratio %.6f\n",
             views[vi].camera_id, views[vi].folder, den > 0 ? sqrt(num / den) : sqrt(num),
             sqrt(a / 3), sqrt(b / 3), b > 0 ? sqrt(a / b) : 0.0);
    }
  }
cmp_fail:
  if (rc < 0) {
    free(st);
    goto out;
  }
  rc = hfc_sh_lighting_write(cmd.output, light);
  if (rc == 0)
    for (size_t vi = 0; vi < n_views; vi++)
      hfc_info("camera %u (%s): %zu samples, RMS residual %.4f %.4f %.4f", views[vi].camera_id,
               views[vi].folder, st[vi].n_samples, st[vi].rms[0], st[vi].rms[1], st[vi].rms[2]);
  free(st);
out:
  if (views)
    for (size_t i = 0; i < n_views; i++) hfc_lightfit_free(views[i].fit);
  free(views);
  free(frames);
  hfc_studio_free(studio);
  hfc_raster_free(r);
  hfc_mesh_free(mesh);
  hfc_mesh_free(ch_tri);
  free(normals);
  free(normals_d);
  free(cuv);
  hfc_image_free(texture);
  hfc_character_eval_free(ev);
  hfc_character_free(ch);
  hfc_image_free(img);
  hfc_image_free(mask);
  hfc_sh_lighting_free(light);
  hfc_sh_lighting_free(truth);
  return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
}
