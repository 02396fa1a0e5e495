# Stage 4: 2D keypoints, keypoints/camXX/NNNNNN_keypoints.json (OpenPose BODY_25 + face + hands).
# KEYPOINTS_FROM names the folder they are imported from, laid out as camXX/NNNNNN_keypoints.json:
# an OpenPose run's output folder, or gt/keypoints of a synthetic studio (relative to the
# studio unless absolute). hfc-kpconv checks every file and rewrites it in OpenPose's layout.
KEYPOINTS_FROM ?= gt/keypoints
KP_SRC := $(if $(filter /%,$(KEYPOINTS_FROM)),$(KEYPOINTS_FROM),$(S)/$(KEYPOINTS_FROM))
KP_SCAN_SRC := $(if $(filter /%,$(KEYPOINTS_FROM)),$(KEYPOINTS_FROM)/scan,$(S)/scan/$(KEYPOINTS_FROM))
KEYPOINTS := $(VIEWS:%=$(S)/keypoints/%_keypoints.json)
SCAN_KEYPOINTS := $(SCAN_VIEWS:%=$(S)/scan/keypoints/%_keypoints.json)

.PHONY: keypoints
keypoints: $(KEYPOINTS) $(SEL_SCAN_VIEWS:%=$(S)/scan/keypoints/%_keypoints.json)

$(S)/keypoints/%_keypoints.json: $(KP_SRC)/%_keypoints.json $(SYNTH_DONE) | $(BIN)/hfc-kpconv
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-kpconv $(KPCONV_OPTS) --quiet -O $(@D) $<
$(S)/scan/keypoints/%_keypoints.json: $(KP_SCAN_SRC)/%_keypoints.json $(SYNTH_DONE) | $(BIN)/hfc-kpconv
	@mkdir -p $(@D)
	$(RUN) $(BIN)/hfc-kpconv $(KPCONV_OPTS) --quiet -O $(@D) $<
