# The demo: the synthetic studio, then the dataset (every stage so far), a contact sheet and a
# summary of what was produced and where.
.PHONY: demo demo-files
CONTACT_VIEWS := $(foreach f,$(CONTACT_FRAMES),$(foreach c,$(CAMERAS),$(c)/$(f)))
# demo-files is the demo without the summary, so that `make -q demo-files` can say up to date.
demo-files: $(DATASET) $(S)/contact.png
demo: demo-files
	@echo "demo: done. Produced in $(STUDIO):"
	@echo "  calib/        the $(words $(CAMERAS)) cameras: COLMAP text model (cameras.txt, images.txt) and EasyMocap intri.yml/extri.yml"
	@echo "  images/       $(words $(CAMERAS)) cameras x $(words $(FRAMES)) frames of the synthetic green-screen studio from hfc-synth (camXX/NNNNNN.png)"
	@echo "  gt/           exact ground truth: masks, meshes, points, keypoints, params, lighting (docs/synth.md)"
	@echo "  masks/        foreground masks from hfc-key (camXX/NNNNNN.png, 0/255 PNG)"
	@echo "  dt/           distance transforms from hfc-dt (camXX/NNNNNN.exr, float32, pixels to the contour)"
	@echo "  keypoints/    OpenPose JSON per camera and frame, checked by hfc-kpconv (camXX/NNNNNN_keypoints.json)"
	$(if $(filter $(MVS),$(DATASET)),@echo "  mvs/          per-frame point clouds from hfc-mvs --engine $(MVS_ENGINE) (NNNNNN.ply)")
	$(if $(filter $(CHAMFER),$(DATASET)),@echo "  chamfer/      per-frame Chamfer supervision clouds from hfc-chamfer (NNNNNN.ply, $(CHAMFER_POINTS) points)")
	$(if $(SCAN_FRAMES),@echo "  scan/         the rest-pose scan ($(words $(SCAN_FRAMES)) frames): images; masks; keypoints and MVS clouds")
	$(if $(filter $(TEMPLATE),$(DATASET)),@echo "  template/     template.ply: the scanned template from hfc-template ($(TEMPLATE_VERTICES) vertices, vertex albedo)")
	$(if $(filter $(CHARACTER),$(DATASET)),@echo "  rig/          character.glb: the rigged character from hfc-rig (glTF 2.0; docs/formats.md)")
	$(if $(LIGHTING),@echo "  lighting.txt  per-camera SH lighting from hfc-lightfit")
	@echo "  contact.png   contact sheet: images, masks, distance transforms (one row each, one column per view)"
	@if command -v oiiotool >/dev/null; then \
	  oiiotool $(foreach v,$(VIEWS),$(S)/masks/$(v).png $(S)/gt/masks/$(v).png --diff --pop --pop) 2>&1 | \
	    awk '/Mean error/ { e = $$4; s += e; if (e > m) m = e; n++ } END { if (n) printf \
	    "  mask accuracy: %.2f%% of pixels differ from gt/masks (mean over %d views, worst %.2f%%)\n", \
	    100 * s / n, n, 100 * m }'; \
	fi

$(S)/contact.png: $(CONTACT_VIEWS:%=$(S)/masks/%.png) $(CONTACT_VIEWS:%=$(S)/dt/%.exr) $(SYNTH_DONE) | $(BIN)/hfc-montage
	$(RUN) $(BIN)/hfc-montage --cols $(words $(CONTACT_VIEWS)) --tile $(CONTACT_TILE) -o $@ \
	  $(CONTACT_VIEWS:%=$(S)/images/%.png) $(CONTACT_VIEWS:%=$(S)/masks/%.png) \
	  $(CONTACT_VIEWS:%=$(S)/dt/%.exr)
