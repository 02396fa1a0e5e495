# The demo: synthetic studio -> masks -> distance transforms -> contact sheet, then a summary.
.PHONY: demo demo-files
# Columns of the contact sheet: every camera for each of $(CONTACT_FRAMES).
CONTACT_VIEWS := $(foreach f,$(CONTACT_FRAMES),$(foreach c,$(CAMERAS),$(c)/$(f)))
# demo-files is the demo without the summary, so that `make -q demo-files` can say up to date.
demo-files: $(STUDIO)/contact.png
# The mask accuracy line needs oiiotool (one run for all views; it is left out without it).
demo: demo-files
	@echo "demo: done. Produced in $(STUDIO):"
	@echo "  calib/        the $(N_CAMERAS) cameras: COLMAP text model (cameras.txt, images.txt) and EasyMocap intri.yml/extri.yml"
	@echo "  images/       $(N_CAMERAS) cameras x $(N_FRAMES) frames of the synthetic green-screen studio from hfc-synth (camXX/NNNNNN.png)"
	@echo "  gt/           exact ground truth: masks, meshes, points, keypoints, params, lighting (docs/synth.md)"
	@echo "  masks/        foreground masks from hfc-key (camXX/NNNNNN.png, 0/255 PNG)"
	@echo "  dt/           distance transforms from hfc-dt (camXX/NNNNNN.exr, float32, pixels to the contour)"
	@echo "  contact.png   contact sheet: images, masks, distance transforms (one row each, one column per view)"
	@if command -v oiiotool >/dev/null; then \
	  oiiotool $(foreach v,$(VIEWS),$(STUDIO)/masks/$(v).png $(STUDIO)/gt/masks/$(v).png --diff --pop --pop) 2>&1 | \
	    awk '/Mean error/ { e = $$4; s += e; if (e > m) m = e; n++ } END { if (n) printf \
	    "  mask accuracy: %.2f%% of pixels differ from gt/masks (mean over %d views, worst %.2f%%)\n", \
	    100 * s / n, n, 100 * m }'; \
	fi

$(STUDIO)/contact.png: $(MASKS) $(DTS) | $(BIN)/hfc-montage
	$(BIN)/hfc-montage --cols $(words $(CONTACT_VIEWS)) --tile $(CONTACT_TILE) -o $@ \
	  $(CONTACT_VIEWS:%=$(STUDIO)/images/%.png) $(CONTACT_VIEWS:%=$(STUDIO)/masks/%.png) \
	  $(CONTACT_VIEWS:%=$(STUDIO)/dt/%.exr)
