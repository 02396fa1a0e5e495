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
