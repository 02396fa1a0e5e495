# Stage 7b: rigging, rig/character.glb: the template with a fitted skeleton (RIG_SKELETON),
# bone-heat skinning weights, rigidity, the embedded graph and landmarks.
CHARACTER := $(S)/rig/character.glb

.PHONY: rig
rig: $(CHARACTER)

$(CHARACTER): $(TEMPLATE) $(SCAN_KEYPOINTS) | $(BIN)/hfc-rig
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-rig $(TEMPLATE) --skeleton $(RIG_SKELETON) $(RIG_OPTS) --quiet --threads $(THREADS) -o $@
