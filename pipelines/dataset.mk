# Everything training needs (docs/formats.md, "The studio folder layout"). A stage joins the
# dataset once its tool exists in this checkout (the stages land one issue at a time), and the
# template and rig need scan frames.
hfc_have = $(wildcard $(HFC_ROOT)/tools/$(1).c)
DATASET := $(CALIB_FILES) $(MASKS) $(DTS) $(KEYPOINTS) $(LIGHTING) \
  $(if $(call hfc_have,hfc-mvs),$(MVS)) \
  $(if $(call hfc_have,hfc-chamfer),$(CHAMFER)) \
  $(if $(SCAN_FRAMES),$(if $(call hfc_have,hfc-template),$(TEMPLATE))) \
  $(if $(SCAN_FRAMES),$(if $(call hfc_have,hfc-rig),$(CHARACTER)))

.PHONY: dataset
dataset: $(DATASET)
