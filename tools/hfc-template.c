/* hfc-template: a watertight, coloured person-specific template mesh from rest-pose scan
 * frames (recon/hfc_template.h; docs/recon.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "geom/hfc_mesh.h"
#include "core/hfc_image.h"
#include "io/hfc_image_io.h"
#include "io/hfc_meshio.h"
#include "render/hfc_raster.h"
#include "render/hfc_render.h"
#include "io/hfc_studio.h"
#include "recon/hfc_template.h"

static struct cmdline {
  const char *studio, *frames, *masks, *cloud, *output, *reference, *preview;
  int vertices, depth, hull_margin, no_colour;
  double samples_per_node, point_weight, turntable;
} cmd = {NULL, "0", "masks", NULL, NULL, NULL, NULL, 5000, 9, 2, 0, 1.5, 4.0, 0.0};

static const hfc_opt OPTS[] = {
    {"studio", 0, HFC_OPT_STRING, &cmd.studio, "DIR",
     "studio folder (calib/, images/, masks); required", NULL, 0, 0},
    {"frames", 0, HFC_OPT_STRING, &cmd.frames, "LIST", "scan frames, comma-separated (default 0)",
     NULL, 0, 0},
    {"masks", 0, HFC_OPT_STRING, &cmd.masks, "SUBDIR",
     "mask folder under DIR (default masks; gt/masks for synthetic ground truth)", NULL, 0, 0},
    {"cloud", 0, HFC_OPT_STRING, &cmd.cloud, "IN.ply",
     "oriented point cloud (repeatable; one per frame, or all in the first frame's coordinates); "
     "required",
     NULL, 0, 0},
    {"vertices", 'n', HFC_OPT_INT, &cmd.vertices, "N", "target vertex count (default 5000)", NULL,
     4, 1e8},
    {"depth", 0, HFC_OPT_INT, &cmd.depth, "D", "Poisson octree depth (default 9)", NULL, 4, 12},
    {"samples-per-node", 0, HFC_OPT_DOUBLE, &cmd.samples_per_node, "S",
     "Poisson minimum points per leaf (default 1.5; 10-20 for noisy clouds)", NULL, 1, 100},
    {"point-weight", 0, HFC_OPT_DOUBLE, &cmd.point_weight, "W",
     "screened Poisson point weight (default 4; 0 unscreened)", NULL, 0, 1000},
    {"hull-margin", 0, HFC_OPT_INT, &cmd.hull_margin, "PX",
     "dilate the masks by PX before trimming (default 2)", NULL, 0, 100},
    {"turntable", 0, HFC_OPT_DOUBLE, &cmd.turntable, "DEG",
     "frame f is the first frame turned by (f - first) DEG about the vertical axis through the "
     "world origin (default 0: a fixed actor)",
     NULL, -360, 360},
    {"no-colour", 0, HFC_OPT_FLAG, &cmd.no_colour, NULL, "skip the per-vertex colour", NULL, 0, 0},
    {"reference", 0, HFC_OPT_STRING, &cmd.reference, "MESH",
     "evaluation: print the two-sided surface (Chamfer) distance to this mesh", NULL, 0, 0},
    {"preview", 0, HFC_OPT_STRING, &cmd.preview, "PNG",
     "also write a picture: shaded grey and coloured, from the first camera and a quarter turn "
     "round",
     NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cmd.output, "OUT",
     "output mesh (.ply binary with vertex colours, or .obj); required", NULL, 0, 0},
    {0}};

static const hfc_tool TOOL = {
    "hfc-template",
    "person-specific template mesh from rest-pose scan frames",
    "hfc-template --studio DIR [--frames LIST] [--masks SUBDIR] --cloud IN.ply [--cloud IN2.ply "
    "...] [--vertices N] -o OUT.ply",
    "Poisson surface (PCL) of the oriented cloud(s), largest component, trimmed to the visual\n"
    "hull of every frame and closed again, QEM-decimated to N vertices, coloured per vertex\n"
    "from the images (z-buffer visibility, view-angle weights, masks). The output is a\n"
    "watertight triangle mesh (every edge in exactly 2 faces, consistent orientation, manifold\n"
    "vertices) with vertex normals and colours; a summary line goes to stderr.",
    "hfc-template --studio studio/scan --masks gt/masks --cloud mvs/000000.ply -o template.ply",
    OPTS,
    0,
    0};

/* Every --cloud value (hfc_cli keeps only the last). */
static int collect_clouds(int argc, char **argv, const char ***out, size_t *n) {
  const char **c = hfc_malloc_array((size_t)argc + 1, sizeof *c);
  if (!c) return HFC_ENOMEM;
  *n = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--")) break;
    if (!strcmp(argv[i], "--cloud") && i + 1 < argc)
      c[(*n)++] = argv[++i];
    else if (!strncmp(argv[i], "--cloud=", 8))
      c[(*n)++] = argv[i] + 8;
  }
  *out = c;
  return 0;
}

static int parse_frames(const char *s, int64_t **out, size_t *n) {
  size_t cap = 1;
  for (const char *p = s; *p; p++) cap += *p == ',';
  int64_t *f = hfc_malloc_array(cap, sizeof *f);
  if (!f) return HFC_ENOMEM;
  *n = 0;
  const char *p = s;
  for (;;) {
    char *end;
    long long v = strtoll(p, &end, 10);
    if (end == p || v < 0 || v > 999999 || (*end && *end != ',')) {
      free(f);
      return hfc_error_set(HFC_EINVAL,
                           "--frames: \"%s\" is not a comma-separated list of frame numbers", s);
    }
    f[(*n)++] = v;
    if (!*end) break;
    p = end + 1;
  }
  *out = f;
  return 0;
}

/* The template seen by camera cam of the first frame: grey shaded and with its colours, two
 * panels side by side, over white. */
static int render_panels(const hfc_studio *s, size_t cam, const hfc_template_frame *fr,
                         const hfc_mesh *m, hfc_image *sheet, int x0) {
  const hfc_studio_camera *c = &s->cameras[cam];
  double R[9], t[3];
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) {
      R[3 * i + j] = 0;
      for (int k = 0; k < 3; k++) R[3 * i + j] += c->R[3 * i + k] * fr->R[3 * k + j];
    }
    t[i] = c->t[i];
    for (int k = 0; k < 3; k++) t[i] += c->R[3 * i + k] * fr->t[k];
  }
  hfc_raster_camera rc_cam;
  HFC_FORWARD_IF_ERROR(
      hfc_raster_camera_from_intrinsics(&c->K, R, t, HFC_RASTER_ZNEAR_DEFAULT, c->name, &rc_cam));
  const int ss = 2;
  hfc_raster *r = NULL;
  hfc_image *fg = NULL;
  float *grey = NULL;
  int rc = 0;
  hfc_raster_mesh rm;
  HFC_CHECK_GOTO(rc, hfc_raster_mesh_from_mesh(m, "template", &rm), out);
  HFC_CHECK_GOTO(rc, hfc_raster_create(ss * c->width, ss * c->height, &r), out);
  HFC_CHECK_GOTO(rc, hfc_image_create(c->width, c->height, 4, HFC_PIXEL_F32, &fg), out);
  HFC_NEW_ARRAY(grey, 3 * m->n_vertices);
  if (!grey) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < 3 * m->n_vertices; i++) grey[i] = 0.75f;
  /* A key light from above and the front, the same on every channel. */
  double sh[27] = {0};
  for (int ch = 0; ch < 3; ch++) {
    sh[9 * ch] = 0.75;
    sh[9 * ch + 1] = 0.25;
    sh[9 * ch + 2] = 0.2;
    sh[9 * ch + 3] = 0.1;
  }
  for (int panel = 0; panel < 2; panel++) {
    hfc_render_albedo alb = {NULL, NULL, NULL, HFC_TEX_CLAMP};
    if (panel == 0)
      alb.colors_f = grey;
    else
      alb.colors = m->colors;
    HFC_CHECK_GOTO(rc, hfc_render_shaded(r, &rm, &rc_cam, &alb, sh, ss, fg, "template"), out);
    for (int y = 0; y < c->height && y < sheet->height; y++) {
      const float *src = hfc_image_row(fg, y);
      uint8_t *dst = hfc_image_row(sheet, y);
      for (int x = 0; x < c->width; x++) {
        int X = x0 + panel * c->width + x;
        if (X >= sheet->width) break;
        for (int k = 0; k < 3; k++) {
          double a = src[4 * x + 3], v = a * src[4 * x + k] + (1 - a) * 1.0;
          v = v < 0 ? 0 : v > 1 ? 1 : v;
          dst[3 * X + k] = (uint8_t)lround(255 * v);
        }
      }
    }
  }
out:
  hfc_raster_free(r);
  hfc_image_free(fg);
  free(grey);
  return rc;
}

static int write_preview(const char *path, const hfc_studio *s, const hfc_template_frame *fr,
                         const hfc_mesh *m) {
  size_t cams[2] = {0, s->n_cameras / 4};
  int n = s->n_cameras >= 4 ? 2 : 1, w = 0, h = 0;
  for (int i = 0; i < n; i++) {
    w += 2 * s->cameras[cams[i]].width;
    if (s->cameras[cams[i]].height > h) h = s->cameras[cams[i]].height;
  }
  hfc_image *sheet = NULL;
  HFC_FORWARD_IF_ERROR(hfc_image_create(w, h, 3, HFC_PIXEL_U8, &sheet));
  memset(sheet->data, 255, sheet->stride * (size_t)h);
  int rc = 0, x0 = 0;
  for (int i = 0; i < n && rc == 0; i++) {
    rc = render_panels(s, cams[i], fr, m, sheet, x0);
    x0 += 2 * s->cameras[cams[i]].width;
  }
  if (rc == 0) rc = hfc_image_write(path, sheet, NULL);
  hfc_image_free(sheet);
  return rc;
}

int main(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&TOOL, rc);
  const char **clouds = NULL;
  size_t n_clouds = 0, n_frames = 0;
  int64_t *fr = NULL;
  hfc_template_frame *frames = NULL;
  hfc_studio *s = NULL;
  hfc_mesh *cloud = NULL, *all = NULL, *tpl = NULL, *ref = NULL;
  if (!cmd.studio)
    rc = hfc_error_set(HFC_EINVAL, "no studio given (--studio DIR)");
  else if (!cmd.output)
    rc = hfc_error_set(HFC_EINVAL, "no output given (-o OUT)");
  else if (!cmd.cloud)
    rc = hfc_error_set(HFC_EINVAL, "no cloud given (--cloud IN.ply)");
  else if (hfc_mesh_format_from_path(cmd.output) == HFC_MESH_FORMAT_UNKNOWN)
    rc = hfc_error_set(HFC_EINVAL, "%s: unknown mesh format (expected .ply or .obj)", cmd.output);
  if (rc == 0) rc = parse_frames(cmd.frames, &fr, &n_frames);
  if (rc == 0 && collect_clouds(argc, argv, &clouds, &n_clouds) < 0) rc = HFC_ENOMEM;
  if (rc == 0 && n_clouds != 1 && n_clouds != n_frames && n_frames != 1)
    rc = hfc_error_set(HFC_EINVAL,
                       "%zu clouds for %zu frames (give one per frame, or frames all in the first "
                       "frame's coordinates)",
                       n_clouds, n_frames);
  if (rc < 0) {
    free(clouds);
    free(fr);
    return hfc_cli_exit(&TOOL, rc);
  }
  HFC_CHECK_GOTO(rc, hfc_studio_open(cmd.studio, &s), out);
  HFC_NEW_ZEROED(frames, n_frames);
  if (!frames) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < n_frames; i++) {
    double a = (double)(fr[i] - fr[0]) * cmd.turntable * M_PI / 180.0, c = cos(a), sn = sin(a);
    /* Rotation about +Y by a (right-handed): x' = c x + s z, z' = -s x + c z. */
    double R[9] = {c, 0, sn, 0, 1, 0, -sn, 0, c};
    frames[i].frame = fr[i];
    memcpy(frames[i].R, R, sizeof R);
  }
  /* All clouds into template (first-frame) coordinates: X = R_i^T X_i. */
  size_t total = 0;
  hfc_mesh **read = NULL;
  HFC_NEW_ZEROED(read, n_clouds);
  if (!read) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (size_t i = 0; i < n_clouds && rc == 0; i++) {
    rc = hfc_mesh_read(clouds[i], &read[i]);
    if (rc == 0 && read[i]->n_vertices == 0)
      rc = hfc_error_set(HFC_EINVAL, "%s: empty point cloud", clouds[i]);
    if (rc == 0 && !read[i]->normals)
      rc = hfc_error_set(HFC_EINVAL,
                         "%s: the cloud has no normals (hfc-mvs and hfc-chamfer write them)",
                         clouds[i]);
    if (rc == 0) total += read[i]->n_vertices;
  }
  if (rc == 0) rc = hfc_mesh_create(total, 0, 0, HFC_MESH_NORMALS, &all);
  for (size_t i = 0, k = 0; i < n_clouds && rc == 0; i++) {
    const hfc_template_frame *f = &frames[n_clouds == n_frames ? i : 0];
    for (size_t v = 0; v < read[i]->n_vertices; v++, k++)
      for (int r = 0; r < 3; r++) {
        const float *p = read[i]->positions + 3 * v, *q = read[i]->normals + 3 * v;
        all->positions[3 * k + r] =
            (float)(f->R[r] * p[0] + f->R[3 + r] * p[1] + f->R[6 + r] * p[2]);
        all->normals[3 * k + r] = (float)(f->R[r] * q[0] + f->R[3 + r] * q[1] + f->R[6 + r] * q[2]);
      }
  }
  for (size_t i = 0; i < n_clouds; i++) hfc_mesh_free(read[i]);
  free(read);
  if (rc < 0) goto out;
  if (cmd.reference) HFC_CHECK_GOTO(rc, hfc_mesh_read(cmd.reference, &ref), out);
  hfc_template_opts o = hfc_template_opts_default();
  o.target_vertices = (size_t)cmd.vertices;
  o.poisson.depth = cmd.depth;
  o.poisson.samples_per_node = (float)cmd.samples_per_node;
  o.poisson.point_weight = (float)cmd.point_weight;
  o.hull_margin_px = cmd.hull_margin;
  o.colour = !cmd.no_colour;
  hfc_template_stats st;
  HFC_CHECK_GOTO(
      rc, hfc_template_build(s, cmd.masks, frames, n_frames, all, clouds[0], &o, &tpl, &st), out);
  hfc_debug(
      "%zu points used, %zu dropped; Poisson %zu vertices %zu faces %zu components; %zu faces "
      "trimmed; %zu vertices seen",
      st.n_points, st.n_points_dropped, st.n_poisson_vertices, st.n_poisson_faces,
      st.n_poisson_components, st.n_trimmed_faces, st.n_coloured);
  if (cmd.preview && o.colour)
    HFC_CHECK_GOTO(rc, write_preview(cmd.preview, s, &frames[0], tpl), out);
  HFC_CHECK_GOTO(rc, hfc_mesh_write(cmd.output, tpl, NULL), out);
  hfc_info(
      "%s: %zu vertices, %zu faces, %zu component%s, watertight %s, genus %ld, %zu of %zu vertices "
      "seen",
      cmd.output, tpl->n_vertices, tpl->n_faces, st.final.n_components,
      st.final.n_components == 1 ? "" : "s", st.final.watertight ? "yes" : "no", st.final.genus,
      st.n_coloured, tpl->n_vertices);
  if (ref) {
    hfc_mesh *reft = NULL;
    HFC_CHECK_GOTO(rc, hfc_mesh_triangulate(ref, &reft), out);
    hfc_surface_distance d, dv;
    rc = hfc_template_surface_distance(tpl, reft, 50000, 1, NULL, NULL, 0, &d);
    if (rc == 0) rc = hfc_template_surface_distance(tpl, reft, 50000, 1, s, frames, n_frames, &dv);
    hfc_mesh_free(reft);
    if (rc < 0) goto out;
    hfc_info(
        "%s vs %s: chamfer %.2f mm (template->reference mean %.2f p95 %.2f max %.2f; "
        "reference->template mean %.2f p95 %.2f max %.2f)",
        cmd.output, cmd.reference, 1e3 * d.chamfer, 1e3 * d.mean_ab, 1e3 * d.p95_ab, 1e3 * d.max_ab,
        1e3 * d.mean_ba, 1e3 * d.p95_ba, 1e3 * d.max_ba);
    hfc_info(
        "%s vs %s seen by the cameras: chamfer %.2f mm (reference->template mean %.2f "
        "p95 %.2f max %.2f over %zu of 50000 samples)",
        cmd.output, cmd.reference, 1e3 * dv.chamfer, 1e3 * dv.mean_ba, 1e3 * dv.p95_ba,
        1e3 * dv.max_ba, dv.n_ba);
  }
out:
  free(clouds);
  free(fr);
  free(frames);
  hfc_studio_free(s);
  hfc_mesh_free(cloud);
  hfc_mesh_free(all);
  hfc_mesh_free(tpl);
  hfc_mesh_free(ref);
  return rc < 0 ? hfc_cli_fail(&TOOL) : 0;
}
