/* The visual hull of one frame: the masks of every camera of a studio, and the point test that
 * hfc-mvs (depth ranges, the hull engine), hfc-chamfer (cropping) and hfc-template (trimming)
 * share. A point is inside the hull when it projects inside the mask (dilated by margin_px) of
 * every camera it projects into; cameras it falls outside of, or behind, do not vote, so a
 * camera that sees only part of the actor does not cut the rest away. A point seen by fewer
 * than min_views cameras is outside. */
#ifndef HFC_HULL_H
#define HFC_HULL_H

#include <stddef.h>
#include <stdint.h>

#include "core/hfc_image.h"
#include "io/hfc_studio.h"

/* Opaque; owned by whoever created it: hfc_hull_free. */
typedef struct hfc_hull hfc_hull;

/* Reads the masks STUDIO/<masks_subdir>/camXX/NNNNNN.png of every camera (sizes checked against
 * the calibration) and precomputes, per camera, the mask dilated by margin_px (0: none) as a
 * distance-free lookup. The studio is borrowed and must outlive the hull. An all-empty mask set
 * is not an error here (callers decide); hfc_hull_n_foreground reports it. */
int hfc_hull_create(const hfc_studio *s, const char *masks_subdir, int64_t frame, int margin_px,
                    int min_views, hfc_hull **out);
void hfc_hull_free(hfc_hull *h);

/* 1 inside, 0 outside (see the top). */
int hfc_hull_contains(const hfc_hull *h, const double X[3]);
/* Number of cameras whose image X projects into (inside the image rectangle, in front). */
int hfc_hull_n_views(const hfc_hull *h, const double X[3]);
/* The (undilated) 0/255 mask of camera cam. Borrowed. */
const hfc_image *hfc_hull_mask(const hfc_hull *h, size_t cam);
/* The mask of camera cam dilated by margin_px (the one hfc_hull_contains tests; the same image
 * as hfc_hull_mask when the margin is 0). Borrowed. */
const hfc_image *hfc_hull_mask_dilated(const hfc_hull *h, size_t cam);
/* min_views as given to hfc_hull_create (at least 1). */
int hfc_hull_min_views(const hfc_hull *h);
/* Foreground pixel count of camera cam's mask. */
size_t hfc_hull_n_foreground(const hfc_hull *h, size_t cam);
/* The studio it was built on. Borrowed. */
const hfc_studio *hfc_hull_studio(const hfc_hull *h);

#endif
