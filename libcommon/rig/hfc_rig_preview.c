/* hfc-rig --preview (first commit: API only). */
#include "rig/hfc_rig_preview.h"

#include "core/hfc_error.h"

void hfc_rig_preview_opts_default(hfc_rig_preview_opts *o) {
  o->size = 512;
  o->n_views = 2;
  o->draw_weights = 1;
  o->draw_graph = 1;
  o->draw_skeleton = 1;
}
int hfc_rig_preview_opts_check(const hfc_rig_preview_opts *o) {
  HFC_RETURN_ERROR_IF(o->size < 16 || o->size > 4096, HFC_EINVAL,
                      "preview: size %d, expected 16..4096", o->size);
  HFC_RETURN_ERROR_IF(o->n_views < 1 || o->n_views > 2, HFC_EINVAL,
                      "preview: %d views, expected 1 or 2", o->n_views);
  return 0;
}
int hfc_rig_preview_render(const hfc_character *c, const hfc_rig_preview_opts *opts,
                           hfc_image **out) {
  (void)c, (void)opts;
  *out = NULL;
  return hfc_error_set(HFC_EUNSUPPORTED, "preview: not implemented yet");
}
int hfc_rig_preview_write(const char *path, const hfc_character *c,
                          const hfc_rig_preview_opts *opts) {
  (void)c, (void)opts;
  return hfc_error_set(HFC_EUNSUPPORTED, "%s: preview not implemented yet", path);
}
