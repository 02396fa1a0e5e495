/* hfc-calib colmap: COLMAP structure-from-motion (sfm), triangulation with known poses
 * (triangulate), and COLMAP models between text and binary (import, export). The COLMAP steps
 * run through libcommon/calib/hfc_colmap_sfm.h, which starts the colmap program with argument
 * vectors (never a shell). */
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "calib/hfc_colmap_run.h"
#include "calib/hfc_colmap_sfm.h"
#include "calib_cmds.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "core/hfc_threads.h"
#include "io/hfc_colmap.h"
#include "io/hfc_studio.h"

static int is_dir(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int check_out_dir(const char *out) {
  if (hfc_path_exists(out) && !is_dir(out))
    return hfc_error_set(HFC_EINVAL, "%s: exists and is not a folder", out);
  return HFC_OK;
}

static void print_stats(const hfc_sfm_stats *st) {
  printf("registered %zu of %zu images, %zu camera%s, %zu points3D, %zu observations, mean track "
         "length %.2f\n",
         st->n_registered, st->n_images_in, st->n_cameras, st->n_cameras == 1 ? "" : "s",
         st->n_points3d, st->n_observations, st->mean_track_length);
  printf("mean reprojection error %.4f px (over observations; COLMAP's mean of point errors "
         "%.4f px)\n",
         st->mean_reproj_px, st->mean_point_error_px);
}

/* ---- sfm ---- */

static struct {
  const char *images, *out, *work;
  int matcher, per_folder, single, per_image, max_image_size, max_features, overlap, init_inl,
      reg_inl, model, seed, attempts, match_attempts;
} sfm = {NULL, NULL, NULL, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 4, 2};

static const char *const MODEL_NAMES[] = {"SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL",
                                          "OPENCV"};

static const hfc_opt SFM_OPTS[] = {
    {"images", 0, HFC_OPT_STRING, &sfm.images, "DIR",
     "the photos: files in DIR, or one folder per camera (DIR/camXX/...)", NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &sfm.out, "DIR",
     "writes DIR/cameras.txt, images.txt, points3D.txt", NULL, 0, 0},
    {"matcher", 0, HFC_OPT_CHOICE, &sfm.matcher, "KIND",
     "exhaustive (every pair) or sequential (neighbours in name order, for video)",
     "exhaustive|sequential", 0, 0},
    {"overlap", 0, HFC_OPT_INT, &sfm.overlap, "N",
     "sequential matcher: match each image with the next N (default 10)", NULL, 1, 1000},
    {"init-min-inliers", 0, HFC_OPT_INT, &sfm.init_inl, "N",
     "inlier matches the initial image pair needs (default 100; lower for small images)", NULL,
     10, 100000},
    {"reg-min-inliers", 0, HFC_OPT_INT, &sfm.reg_inl, "N",
     "2D-3D inliers a new image needs to register (default 30)", NULL, 6, 100000},
    {"camera-per-folder", 0, HFC_OPT_FLAG, &sfm.per_folder, NULL,
     "one COLMAP camera per folder (default for DIR/camXX/ layouts)", NULL, 0, 0},
    {"single-camera", 0, HFC_OPT_FLAG, &sfm.single, NULL,
     "one COLMAP camera for all images (default for a flat folder)", NULL, 0, 0},
    {"camera-per-image", 0, HFC_OPT_FLAG, &sfm.per_image, NULL,
     "one COLMAP camera per image (zooming or unknown cameras)", NULL, 0, 0},
    {"max-image-size", 0, HFC_OPT_INT, &sfm.max_image_size, "PX",
     "SIFT on images downscaled to at most PX on the long side (default 3200)", NULL, 16, 100000},
    {"max-features", 0, HFC_OPT_INT, &sfm.max_features, "N",
     "at most N SIFT features per image (default 8192; fewer match faster)", NULL, 100, 1000000},
    {"camera-model", 0, HFC_OPT_CHOICE, &sfm.model, "MODEL",
     "COLMAP camera model to estimate (default SIMPLE_RADIAL)",
     "SIMPLE_PINHOLE|PINHOLE|SIMPLE_RADIAL|RADIAL|OPENCV", 0, 0},
    {"seed", 0, HFC_OPT_INT, &sfm.seed, "N",
     "COLMAP --random_seed for every step (default 0; see docs on repeatability)",
     NULL, 0, 2147483647},
    {"mapper-attempts", 0, HFC_OPT_INT, &sfm.attempts, "N",
     "mapper runs with seeds SEED, SEED+1, ... on the one database; the model with the most "
     "registered images is kept (default 4; stops early when all are registered)",
     NULL, 1, 100},
    {"match-attempts", 0, HFC_OPT_INT, &sfm.match_attempts, "N",
     "rounds of matching: while the best model misses images, the matches are cleared and "
     "matched again (COLMAP's verification is clock-seeded), then the mapper attempts rerun "
     "(default 2)",
     NULL, 1, 20},
    {"work", 0, HFC_OPT_STRING, &sfm.work, "DIR",
     "COLMAP's database, log and raw models (default OUT/colmap-work)", NULL, 0, 0},
    {0}};

static const hfc_tool SFM_TOOL = {
    "hfc-calib colmap sfm",
    "COLMAP structure-from-motion on a set of photos (CPU SIFT, matcher, mapper)",
    "hfc-calib colmap sfm --images DIR -o OUT_DIR [options]",
    "Runs colmap feature_extractor (CPU SIFT), exhaustive_matcher or sequential_matcher (CPU)\n"
    "and mapper, then writes the largest reconstruction as a COLMAP text model into OUT_DIR\n"
    "and prints the registered count and the mean reprojection error. Every file in DIR must\n"
    "be an image. A studio layout (DIR/camXX/...) gets one camera per folder; a flat folder is\n"
    "taken as photos from one camera and gets one shared camera (--camera-per-image otherwise).\n"
    "The result is checked against that choice.",
    "hfc-calib colmap sfm --images photos/ -o sparse/ --matcher sequential --max-image-size 1024",
    SFM_OPTS,
    0,
    0};

static int run_sfm(void) {
  int rc = HFC_OK;
  hfc_colmap_model *m = NULL;
  hfc_sfm_stats st;
  char work[4096];
  hfc_sfm_opts o = {0};
  o.image_dir = sfm.images;
  o.matcher = sfm.matcher;
  o.cameras = sfm.per_folder  ? HFC_SFM_CAMERA_PER_FOLDER
              : sfm.single    ? HFC_SFM_SINGLE_CAMERA
              : sfm.per_image ? HFC_SFM_CAMERA_PER_IMAGE
                              : HFC_SFM_CAMERA_AUTO;
  o.max_image_size = sfm.max_image_size;
  o.max_features = sfm.max_features;
  o.overlap = sfm.overlap;
  o.init_min_inliers = sfm.init_inl;
  o.reg_min_inliers = sfm.reg_inl;
  o.camera_model = MODEL_NAMES[sfm.model];
  o.threads = hfc_threads_get();
  o.seed = sfm.seed;
  o.mapper_attempts = sfm.attempts;
  o.match_attempts = sfm.match_attempts;
  HFC_FORWARD_IF_ERROR(check_out_dir(sfm.out));
  if (sfm.work)
    snprintf(work, sizeof work, "%s", sfm.work);
  else
    HFC_FORWARD_IF_ERROR(hfc_path_join(work, sizeof work, sfm.out, "colmap-work"));
  o.work_dir = work;
  HFC_CHECK_GOTO(rc, hfc_colmap_sfm(&o, &m, &st), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(sfm.out), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_write(sfm.out, m, HFC_COLMAP_TEXT), out);
  print_stats(&st);
out:
  hfc_colmap_model_free(m);
  return rc;
}

static int cmd_sfm(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&SFM_TOOL, argc, argv, &argi);
  if (!rc && (!sfm.images || !sfm.out))
    rc = hfc_error_set(HFC_EINVAL, "--images and -o are required");
  if (!rc && sfm.per_folder + sfm.single + sfm.per_image > 1)
    rc = hfc_error_set(HFC_EINVAL,
                       "--camera-per-folder, --single-camera and --camera-per-image exclude "
                       "each other");
  if (rc) return hfc_cli_exit(&SFM_TOOL, rc);
  if (run_sfm() < 0) return hfc_cli_fail(&SFM_TOOL);
  return 0;
}

/* ---- triangulate ---- */

static struct {
  const char *studio, *out, *work, *images, *ext;
  int frame, refine, max_image_size;
} tri = {NULL, NULL, NULL, "images", ".png", 0, 0, 0};

static const hfc_opt TRI_OPTS[] = {
    {"studio", 0, HFC_OPT_STRING, &tri.studio, "DIR", "studio folder (DIR/calib/, DIR/images/)",
     NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &tri.out, "DIR",
     "writes DIR/cameras.txt, images.txt, points3D.txt", NULL, 0, 0},
    {"frame", 0, HFC_OPT_INT, &tri.frame, "N", "frame to match across cameras (default 0)", NULL,
     0, 999999},
    {"images", 0, HFC_OPT_STRING, &tri.images, "SUBDIR", "image folder (default images)", NULL, 0,
     0},
    {"refine-poses", 0, HFC_OPT_FLAG, &tri.refine, NULL,
     "let COLMAP's bundle_adjuster move the poses afterwards (intrinsics stay)", NULL, 0, 0},
    {"max-image-size", 0, HFC_OPT_INT, &tri.max_image_size, "PX",
     "SIFT on images downscaled to at most PX (default 3200)", NULL, 16, 100000},
    {"work", 0, HFC_OPT_STRING, &tri.work, "DIR",
     "COLMAP's database, log and raw models (default OUT/colmap-work)", NULL, 0, 0},
    {0}};

static const hfc_tool TRI_TOOL = {
    "hfc-calib colmap triangulate",
    "COLMAP point_triangulator with the studio's known poses",
    "hfc-calib colmap triangulate --studio DIR -o OUT_DIR [--frame N] [--refine-poses]",
    "Matches the images of one frame (CPU SIFT, exhaustive matcher) and triangulates 3D points\n"
    "with the studio's cameras held fixed: point_triangulator with Mapper.ba_refine_focal_length,\n"
    "ba_refine_principal_point and ba_refine_extra_params 0 (COLMAP 3.8 never moves poses\n"
    "there). The poses COLMAP writes back are compared with ours (1e-12) and restored\n"
    "bit-exactly; any larger change fails. --refine-poses runs bundle_adjuster afterwards,\n"
    "which may move the poses, never the intrinsics.",
    "hfc-calib colmap triangulate --studio studio/ --frame 0 -o studio/sparse",
    TRI_OPTS,
    0,
    0};

static int run_tri(void) {
  int rc = HFC_OK;
  hfc_studio *s = NULL;
  hfc_colmap_model *in = NULL, *m = NULL;
  hfc_sfm_stats st;
  char work[4096], imgdir[4096];
  HFC_FORWARD_IF_ERROR(check_out_dir(tri.out));
  HFC_CHECK_GOTO(rc, hfc_studio_open(tri.studio, &s), out);
  /* Every image must exist, decode and match the calibration before COLMAP starts. */
  for (size_t c = 0; c < s->n_cameras; c++) {
    hfc_image *img = NULL;
    HFC_CHECK_GOTO(rc, hfc_studio_read_rgb(s, tri.images, c, tri.frame, &img), out);
    hfc_image_free(img);
  }
  HFC_CHECK_GOTO(rc, hfc_colmap_model_from_studio(s, tri.frame, tri.ext, &in), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(imgdir, sizeof imgdir, tri.studio, tri.images), out);
  if (tri.work)
    snprintf(work, sizeof work, "%s", tri.work);
  else
    HFC_CHECK_GOTO(rc, hfc_path_join(work, sizeof work, tri.out, "colmap-work"), out);
  hfc_triangulate_opts o = {imgdir, work, tri.refine, tri.max_image_size, hfc_threads_get()};
  HFC_CHECK_GOTO(rc, hfc_colmap_triangulate(in, &o, &m, &st), out);
  double dq, dt;
  HFC_CHECK_GOTO(rc, hfc_colmap_pose_diff(in, m, tri.out, &dq, &dt), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(tri.out), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_write(tri.out, m, HFC_COLMAP_TEXT), out);
  print_stats(&st);
  printf("poses %s: max |dq| %.3g, max |dt| %.3g\n", tri.refine ? "refined" : "kept", dq, dt);
out:
  hfc_studio_free(s);
  hfc_colmap_model_free(in);
  hfc_colmap_model_free(m);
  return rc;
}

static int cmd_triangulate(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&TRI_TOOL, argc, argv, &argi);
  if (!rc && (!tri.studio || !tri.out))
    rc = hfc_error_set(HFC_EINVAL, "--studio and -o are required");
  if (rc) return hfc_cli_exit(&TRI_TOOL, rc);
  if (run_tri() < 0) return hfc_cli_fail(&TRI_TOOL);
  return 0;
}

/* ---- import / export ---- */

static struct {
  const char *out;
  int type, per_folder;
} ie = {NULL, -1, 0};

static const hfc_opt IE_OPTS[] = {
    {"output", 'o', HFC_OPT_STRING, &ie.out, "DIR", "output model folder (created)", NULL, 0, 0},
    {"type", 't', HFC_OPT_CHOICE, &ie.type, "TYPE",
     "files to write (import: txt, export: bin by default)", "txt|bin", 0, 0},
    {"camera-per-folder", 0, HFC_OPT_FLAG, &ie.per_folder, NULL,
     "refuse a model whose camera folders (camXX/...) share a camera or split one", NULL, 0, 0},
    {0}};

static const hfc_tool IMPORT_TOOL = {
    "hfc-calib colmap import", "read a COLMAP model (text or binary), check it, write it as text",
    "hfc-calib colmap import MODEL_DIR -o OUT_DIR [--camera-per-folder]",
    "Reads MODEL_DIR (cameras, images, points3D as .bin, read first as COLMAP does, or .txt),\n"
    "checks it strictly (io/hfc_colmap.h) and writes the text model that hifecap's tools read.",
    "hfc-calib colmap import colmap_project/sparse/0 -o studio/calib --camera-per-folder",
    IE_OPTS, 1, 1};

static const hfc_tool EXPORT_TOOL = {
    "hfc-calib colmap export", "write a model as COLMAP binary (or text) for COLMAP's own tools",
    "hfc-calib colmap export MODEL_DIR -o OUT_DIR [--type bin|txt]",
    "Reads MODEL_DIR (text or binary), checks it and writes OUT_DIR/cameras.bin, images.bin,\n"
    "points3D.bin (--type txt: text).",
    "hfc-calib colmap export studio/calib -o colmap_project/sparse/0", IE_OPTS, 1, 1};

static int run_ie(const char *in, int is_export) {
  int rc = HFC_OK;
  hfc_colmap_model *m = NULL;
  int type = ie.type >= 0 ? ie.type : is_export;
  if (!hfc_path_exists(in)) return hfc_error_set(HFC_ENOENT, "%s: no such folder", in);
  if (!is_dir(in)) return hfc_error_set(HFC_EINVAL, "%s: not a folder", in);
  HFC_FORWARD_IF_ERROR(check_out_dir(ie.out));
  HFC_CHECK_GOTO(rc, hfc_colmap_read(in, &m), out);
  if (ie.per_folder) HFC_CHECK_GOTO(rc, hfc_colmap_check_per_folder(m, in), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(ie.out), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_write(ie.out, m, type ? HFC_COLMAP_BINARY : HFC_COLMAP_TEXT), out);
  hfc_info("%s: wrote a COLMAP %s model: %zu cameras, %zu images, %zu points3D", ie.out,
           type ? "binary" : "text", m->n_cameras, m->n_images, m->n_points3d);
out:
  hfc_colmap_model_free(m);
  return rc;
}

static int cmd_ie(int argc, char **argv, int is_export) {
  const hfc_tool *t = is_export ? &EXPORT_TOOL : &IMPORT_TOOL;
  int argi, rc = hfc_cli_parse(t, argc, argv, &argi);
  if (!rc && !ie.out) rc = hfc_error_set(HFC_EINVAL, "-o is required");
  if (rc) return hfc_cli_exit(t, rc);
  if (run_ie(argv[argi], is_export) < 0) return hfc_cli_fail(t);
  return 0;
}

static int cmd_import(int argc, char **argv) { return cmd_ie(argc, argv, 0); }
static int cmd_export(int argc, char **argv) { return cmd_ie(argc, argv, 1); }

/* ---- dispatch ---- */

typedef struct sub {
  const char *name, *purpose;
  int (*run)(int, char **);
} sub;

static const sub SUBS[] = {
    {"sfm", "structure-from-motion on photos (feature_extractor, matcher, mapper)", cmd_sfm},
    {"triangulate", "3D points from the studio's known poses (point_triangulator)",
     cmd_triangulate},
    {"import", "COLMAP model (text or binary) -> checked text model", cmd_import},
    {"export", "model -> COLMAP binary (or text)", cmd_export},
};

static void usage(FILE *f) {
  fprintf(f, "hfc-calib colmap - COLMAP through its command line\n\n"
             "Usage: hfc-calib colmap SUBCOMMAND [options]  (hfc-calib colmap SUBCOMMAND --help)\n\n");
  for (size_t i = 0; i < sizeof SUBS / sizeof SUBS[0]; i++)
    fprintf(f, "  %-12s %s\n", SUBS[i].name, SUBS[i].purpose);
  fprintf(f, "\nThe colmap program is $HFC_COLMAP or colmap from PATH.\n\n"
             "Example:\n  hfc-calib colmap sfm --images photos/ -o sparse/\n");
}

int hfc_calib_cmd_colmap(int argc, char **argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
    usage(stdout);
    return 0;
  }
  if (!strcmp(argv[1], "--version")) {
    char v[64];
    int cuda = 0;
    if (hfc_colmap_version(v, sizeof v, &cuda) < 0) {
      fprintf(stderr, "hfc-calib colmap: %s\n", hfc_error_message());
      return 1;
    }
    printf("colmap %s (%s CUDA)\n", v, cuda ? "with" : "without");
    return 0;
  }
  for (size_t i = 0; i < sizeof SUBS / sizeof SUBS[0]; i++)
    if (!strcmp(argv[1], SUBS[i].name)) {
      char name[64];
      snprintf(name, sizeof name, "hfc-calib colmap %s", SUBS[i].name);
      argv[1] = name;
      return SUBS[i].run(argc - 1, argv + 1);
    }
  fprintf(stderr, "hfc-calib colmap: unknown subcommand '%s' (sfm, triangulate, import, export)\n",
          argv[1]);
  return 2;
}
