# Stage 7b: rigging, rig/character.glb: the template with a skeleton (RIG_SKELETON) fitted to
# the scan's triangulated keypoints (first scan frame), bone-heat skinning weights, rigidity
# from the albedo, the embedded graph and landmarks; rig/preview.png shows them.
CHARACTER := $(S)/rig/character.glb

.PHONY: rig
rig: $(CHARACTER)

$(CHARACTER): $(TEMPLATE) $(SCAN_KEYPOINTS) | $(BIN)/hfc-rig
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-rig $(TEMPLATE) --skeleton $(RIG_SKELETON) \
	  $(if $(SCAN_KEYPOINTS),--keypoints $(S)/scan --keypoints-subdir keypoints --scan-frame $(call frame_list,$(firstword $(SCAN_FRAMES)))) \
	  --preview $(S)/rig/preview.png $(RIG_OPTS) --quiet --threads $(THREADS) -o $@
