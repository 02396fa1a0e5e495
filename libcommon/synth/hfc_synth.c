/* hfc_synth_run: options, presets and the order in which a studio is written. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_log.h"
#include "core/hfc_path.h"
#include "synth/hfc_synth_internal.h"

int hfc_synth_opts_preset(int preset, hfc_synth_opts *o) {
  memset(o, 0, sizeof *o);
  o->seed = 1;
  o->radius = 3.0;
  o->cam_height = 1.6;
  o->focal_px = 0;
  o->fps = 30;
  o->clip_start = 0.5;
  o->clothing = HFC_SYNTH_CLOTHING_SKIRT;
  o->ssaa = 3;
  o->wrinkles = o->skirt_lag = o->expressions = o->fingers = o->shadows = 1;
  o->noise = 0.01;
  o->blur = 0;
  o->jpeg_quality = 0;
  o->keypoint_noise = 1.0;
  switch (preset) {
    case HFC_SYNTH_PRESET_TINY:
      o->n_cameras = 4;
      o->width = o->height = 256;
      o->n_frames = 10;
      o->n_scan_frames = 1;
      o->n_board_frames = 48;
      return HFC_OK;
    case HFC_SYNTH_PRESET_FULL:
      o->n_cameras = 12;
      o->radius = 3.2;
      o->width = o->height = 512;
      o->n_frames = 60;
      o->n_scan_frames = 3;
      o->n_board_frames = 144;
      return HFC_OK;
  }
  return hfc_error_set(HFC_EINVAL, "--preset: unknown preset %d", preset);
}

int hfc_synth_opts_check(const hfc_synth_opts *o) {
  HFC_RETURN_ERROR_IF(!o->out_dir || !*o->out_dir, HFC_EINVAL, "-o STUDIO_DIR is required");
  HFC_RETURN_ERROR_IF(o->n_cameras < 1 || o->n_cameras > 100, HFC_EINVAL,
                      "--cameras: %d is not in 1..100", o->n_cameras);
  HFC_RETURN_ERROR_IF(!(o->radius >= 1.0 && o->radius <= 50.0), HFC_EINVAL,
                      "--radius: %g is not in 1..50 m", o->radius);
  HFC_RETURN_ERROR_IF(!(o->cam_height >= 0.1 && o->cam_height <= 10.0), HFC_EINVAL,
                      "--cam-height: %g is not in 0.1..10 m", o->cam_height);
  HFC_RETURN_ERROR_IF(!(o->focal_px == 0 || (o->focal_px >= 10 && o->focal_px <= 1e6)),
                      HFC_EINVAL, "--focal: %g is not 0 (auto) or in 10..1e6 px", o->focal_px);
  HFC_RETURN_ERROR_IF(o->width < 16 || o->height < 16 || o->width > 8192 || o->height > 8192,
                      HFC_EINVAL, "--size: %dx%d is not in 16..8192 per side", o->width,
                      o->height);
  HFC_RETURN_ERROR_IF(o->n_frames < 1 || o->n_frames > 100000, HFC_EINVAL,
                      "--frames: %d is not in 1..100000", o->n_frames);
  HFC_RETURN_ERROR_IF(!(o->fps >= 1 && o->fps <= 1000), HFC_EINVAL, "--fps: %g is not in 1..1000",
                      o->fps);
  HFC_RETURN_ERROR_IF(!(o->clip_start >= 0 && o->clip_start <= 1e5), HFC_EINVAL,
                      "--clip-start: %g is not in 0..1e5 s", o->clip_start);
  HFC_RETURN_ERROR_IF(o->clothing != HFC_SYNTH_CLOTHING_SKIRT &&
                          o->clothing != HFC_SYNTH_CLOTHING_TIGHTS,
                      HFC_EINVAL, "--clothing: unknown kind %d", o->clothing);
  HFC_RETURN_ERROR_IF(o->ssaa < 1 || o->ssaa > 8, HFC_EINVAL, "--ssaa: %d is not in 1..8",
                      o->ssaa);
  HFC_RETURN_ERROR_IF(!(o->noise >= 0 && o->noise <= 0.5), HFC_EINVAL,
                      "--noise: %g is not in 0..0.5", o->noise);
  HFC_RETURN_ERROR_IF(!(o->blur >= 0 && o->blur <= 50), HFC_EINVAL, "--blur: %g is not in 0..50 px",
                      o->blur);
  HFC_RETURN_ERROR_IF(o->jpeg_quality < 0 || o->jpeg_quality > 100, HFC_EINVAL,
                      "--jpeg: %d is not in 1..100", o->jpeg_quality);
  HFC_RETURN_ERROR_IF(!(o->keypoint_noise >= 0 && o->keypoint_noise <= 100), HFC_EINVAL,
                      "--keypoint-noise: %g is not in 0..100 px", o->keypoint_noise);
  HFC_RETURN_ERROR_IF(o->n_scan_frames < 0 || o->n_scan_frames > 1000, HFC_EINVAL,
                      "--scan-frames: %d is not in 0..1000", o->n_scan_frames);
  HFC_RETURN_ERROR_IF(o->n_board_frames < 0 || o->n_board_frames > 10000, HFC_EINVAL,
                      "--board-frames: %d is not in 0..10000", o->n_board_frames);
  return HFC_OK;
}

int hfc_synth_run(const hfc_synth_opts *o) {
  HFC_FORWARD_IF_ERROR(hfc_synth_opts_check(o));
  int rc = HFC_OK;
  hfc_synth_camera *cams = NULL;
  hfc__backdrop *backdrops = NULL;
  hfc__actor *actor = NULL;
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs(o->out_dir), out);
  HFC_CHECK_GOTO(rc, hfc__actor_create(o, &actor), out);
  double target[3];
  hfc__actor_centre(actor, target);
  HFC_NEW_ZEROED(cams, (size_t)o->n_cameras);
  HFC_NEW_ZEROED(backdrops, (size_t)o->n_cameras);
  if (!cams || !backdrops) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "synth: out of memory");
  hfc_synth_camera_ring(o, target, cams);
  for (int k = 0; k < o->n_cameras; k++)
    HFC_CHECK_GOTO(rc, hfc__backdrop_create(o, &cams[k], k, &backdrops[k]), out);

  hfc_info("%d cameras %dx%d, %d frames, %d scan frames, %d board frames", o->n_cameras, o->width,
           o->height, o->n_frames, o->n_scan_frames, o->n_board_frames);
  HFC_CHECK_GOTO(rc, hfc__write_calib(o->out_dir, cams, o->n_cameras, o->n_frames), out);
  HFC_CHECK_GOTO(rc, hfc__actor_sequence(actor, o, cams, backdrops, o->out_dir, 0), out);
  if (o->n_scan_frames > 0) {
    char scan[4096];
    HFC_CHECK_GOTO(rc, hfc_path_join(scan, sizeof scan, o->out_dir, "scan"), out);
    HFC_CHECK_GOTO(rc, hfc__write_calib(scan, cams, o->n_cameras, o->n_scan_frames), out);
    HFC_CHECK_GOTO(rc, hfc__actor_sequence(actor, o, cams, backdrops, scan, 1), out);
  }
  HFC_CHECK_GOTO(rc, hfc__boards_render(o, cams, backdrops, target), out);
out:
  if (backdrops)
    for (int k = 0; k < o->n_cameras; k++) hfc__backdrop_clear(&backdrops[k]);
  free(backdrops);
  free(cams);
  hfc__actor_free(actor);
  return rc;
}
