/* COLMAP's dense path with the studio's poses:
 *   1. WORK/sparse: the studio's cameras for the frame (hfc_colmap_model_from_studio), text;
 *   2. image_undistorter of DIR/images into WORK/dense (COLMAP's workspace layout), and again of
 *      DIR/<masks> into WORK/dense_masks, so that masks are undistorted exactly as the images;
 *   3. the undistorted masks renamed to WORK/dense/masks/<image name>.png, COLMAP's naming for
 *      StereoFusion.mask_path;
 *   4. patch_match_stereo (geometric consistency) and stereo_fusion of the geometric maps;
 *   5. WORK/fused.ply copied atomically to out_ply.
 * COLMAP's patch_match_stereo exists only in CUDA builds, so without CUDA nothing runs and the
 * error says so before any file is written. */
#include "recon/hfc_mvs_colmap.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_colmap_run.h"
#include "calib/hfc_colmap_sfm.h"
#include "core/hfc_atomic.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "core/hfc_path.h"
#include "io/hfc_colmap.h"

#define PATH_CAP 4096

int hfc_mvs_colmap_has_cuda(void) {
  int cuda = 0;
  HFC_FORWARD_IF_ERROR(hfc_colmap_version(NULL, 0, &cuda));
  return cuda;
}

static int require_cuda(void) {
  char version[64];
  int cuda = 0;
  HFC_FORWARD_IF_ERROR(hfc_colmap_version(version, sizeof version, &cuda));
  if (!cuda)
    return hfc_error_set(HFC_EUNSUPPORTED,
                         "colmap %s was built without CUDA, so patch_match_stereo cannot run; use "
                         "--engine cpu",
                         version);
  return HFC_OK;
}

static int copy_file_atomic(const char *from, const char *to) {
  uint8_t *buf;
  size_t n;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(from, (size_t)1 << 34, &buf, &n));
  int rc = hfc_atomic_write_buffer(to, buf, n);
  free(buf);
  return rc;
}

int hfc_mvs_colmap_run(const hfc_studio *s, int64_t frame, const char *masks_subdir,
                       const char *work_dir, const char *out_ply) {
  int rc = HFC_OK;
  hfc_colmap_model *m = NULL;
  char log[PATH_CAP], sparse[PATH_CAP], dense[PATH_CAP], dmask[PATH_CAP], images[PATH_CAP],
      masks[PATH_CAP], fused[PATH_CAP], list[PATH_CAP];
  if (!masks_subdir) masks_subdir = "masks";
  HFC_FORWARD_IF_ERROR(require_cuda());
  HFC_CHECK_GOTO(rc, hfc_colmap_model_from_studio(s, frame, ".png", &m), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(work_dir), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(log, sizeof log, work_dir, "colmap.log"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(sparse, sizeof sparse, work_dir, "sparse"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(dense, sizeof dense, work_dir, "dense"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(dmask, sizeof dmask, work_dir, "dense_masks"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(fused, sizeof fused, work_dir, "fused.ply"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(images, sizeof images, s->dir, "images"), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(masks, sizeof masks, s->dir, masks_subdir), out);
  HFC_CHECK_GOTO(rc, hfc_path_join(list, sizeof list, work_dir, "image_list.txt"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(sparse), out);
  HFC_CHECK_GOTO(rc, hfc_colmap_write(sparse, m, HFC_COLMAP_TEXT), out);
  {
    hfc_atomic_file *f;
    HFC_CHECK_GOTO(rc, hfc_atomic_open(list, &f), out);
    for (size_t i = 0; i < m->n_images; i++) fprintf(hfc_atomic_fp(f), "%s\n", m->images[i].name);
    HFC_CHECK_GOTO(rc, hfc_atomic_commit(f), out);
  }
  {
    const char *a[] = {"image_undistorter", "--image_path", images, "--input_path", sparse,
                       "--output_path", dense, "--output_type", "COLMAP", "--image_list_path",
                       list, NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
    const char *b[] = {"image_undistorter", "--image_path", masks, "--input_path", sparse,
                       "--output_path", dmask, "--output_type", "COLMAP", "--image_list_path",
                       list, NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(b, log), out);
  }
  for (size_t i = 0; i < m->n_images; i++) {
    char from[PATH_CAP], to[PATH_CAP], rel[PATH_CAP];
    snprintf(rel, sizeof rel, "images/%s", m->images[i].name);
    HFC_CHECK_GOTO(rc, hfc_path_join(from, sizeof from, dmask, rel), out);
    snprintf(rel, sizeof rel, "masks/%s.png", m->images[i].name);
    HFC_CHECK_GOTO(rc, hfc_path_join(to, sizeof to, dense, rel), out);
    HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(to), out);
    if (rename(from, to) != 0)
      HFC_FAIL_GOTO(rc, out, HFC_EIO, "%s: cannot move to %s: %s", from, to, strerror(errno));
  }
  {
    char mpath[PATH_CAP];
    HFC_CHECK_GOTO(rc, hfc_path_join(mpath, sizeof mpath, dense, "masks"), out);
    const char *a[] = {"patch_match_stereo", "--workspace_path", dense, "--workspace_format",
                       "COLMAP", "--PatchMatchStereo.geom_consistency", "true", NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(a, log), out);
    const char *b[] = {"stereo_fusion", "--workspace_path", dense, "--workspace_format", "COLMAP",
                       "--input_type", "geometric", "--StereoFusion.mask_path", mpath,
                       "--output_path", fused, NULL};
    HFC_CHECK_GOTO(rc, hfc_colmap_exec(b, log), out);
  }
  HFC_CHECK_GOTO(rc, copy_file_atomic(fused, out_ply), out);
out:
  hfc_colmap_model_free(m);
  return rc;
}
