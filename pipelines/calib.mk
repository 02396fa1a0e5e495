# Stage 1b: the cameras, calib/ (COLMAP text model + EasyMocap YAML). CALIB_SOURCE:
#   synth   hfc-synth wrote them (the synthetic studio's exact cameras);
#   given   the studio brings its own calib/ (a recorded studio calibrated elsewhere);
#   boards  hfc-calib intrinsics per camera, then extrinsics, from the board sequence in
#           CALIB_BOARDS (a folder with images/camXX/NNNNNN.png; relative to the studio);
#   colmap  hfc-calib colmap sfm over the studio's first frame (CALIB_COLMAP_FRAME).
CALIB_SOURCE ?= given

.PHONY: calib
calib: $(CALIB_FILES)

ifeq ($(CALIB_SOURCE),given)
$(CALIB_FILES):
	@echo "calib: $@ is missing; CALIB_SOURCE=given expects the studio's own calib/ (or set CALIB_SOURCE=boards|colmap)" >&2; exit 1
endif

ifeq ($(CALIB_SOURCE),boards)
# Intrinsics per camera from every board image of that camera (calib-intrinsics/camXX/), then
# all poses at once by bundle adjustment (CALIB_WORLD_OPTS: --world-board F or --floor F).
CALIB_BOARDS_DIR := $(if $(filter /%,$(CALIB_BOARDS)),$(CALIB_BOARDS),$(S)/$(CALIB_BOARDS))
CALIB_BOARD_OPTS = --pattern $(CALIB_PATTERN) --cols $(CALIB_COLS) --rows $(CALIB_ROWS) --square $(CALIB_SQUARE)
CALIB_INTRINSICS := $(CAMERAS:%=$(S)/calib-intrinsics/%/cameras.txt)
$(S)/calib-intrinsics/%/cameras.txt: $(SYNTH_DONE) | $(BIN)/hfc-calib
	$(RUN) $(BIN)/hfc-calib intrinsics $(CALIB_BOARD_OPTS) $(CALIB_INTRINSICS_OPTS) --quiet -o $(@D) $(CALIB_BOARDS_DIR)/images/$*/*.png
$(CALIB_FILES) &: $(CALIB_INTRINSICS) | $(BIN)/hfc-calib
	$(RUN) $(BIN)/hfc-calib extrinsics $(CALIB_BOARD_OPTS) --intrinsics $(S)/calib-intrinsics \
	  $(CALIB_WORLD_OPTS) $(CALIB_EXTRINSICS_OPTS) --quiet -o $(S)/calib $(CALIB_BOARDS_DIR)
endif

ifeq ($(CALIB_SOURCE),colmap)
# COLMAP structure-from-motion over one frame of every camera (CALIB_COLMAP_FRAME), one COLMAP
# camera per camXX folder; the frame's images are linked into calib-colmap/images/camXX/.
# COLMAP's scale is arbitrary: the reconstruction stages assume metres, so scale the model
# (or calibrate with boards) before running them on a recorded studio.
CALIB_COLMAP_IMAGES := $(CAMERAS:%=$(S)/images/%/$(CALIB_COLMAP_FRAME).png)
$(CALIB_FILES) &: $(CALIB_COLMAP_IMAGES) $(SYNTH_DONE) | $(BIN)/hfc-calib
	rm -rf $(S)/calib-colmap && mkdir -p $(S)/calib-colmap/images
	for c in $(CAMERAS); do mkdir -p $(S)/calib-colmap/images/$$c && \
	  ln -s ../../../images/$$c/$(CALIB_COLMAP_FRAME).png $(S)/calib-colmap/images/$$c/; done
	$(RUN) $(BIN)/hfc-calib colmap sfm --images $(S)/calib-colmap/images $(CALIB_COLMAP_OPTS) --quiet -o $(S)/calib
endif
