# The demo: sample -> masks -> distance transforms -> contact sheet, then a summary.
.PHONY: demo demo-files
# demo-files is the demo without the summary, so that `make -q demo-files` can say up to date.
demo-files: $(STUDIO)/contact.png
demo: demo-files
	@echo "demo: done. Produced in $(STUDIO):"
	@echo "  greenscreen/  $(N_FRAMES) procedural green-screen frames (frame_*.png) with ground-truth alpha (alpha_*.png)"
	@echo "  masks/        foreground masks from hfc-key (0/255 PNG)"
	@echo "  despill/      spill-suppressed RGB from hfc-key --despill"
	@echo "  dt/           distance transforms from hfc-dt (float32 EXR, pixels to the contour)"
	@echo "  contact.png   contact sheet: frames, masks, distance transforms (one row each)"

$(STUDIO)/contact.png: $(FRAMES) $(MASKS) $(DTS) | $(BIN)/hfc-montage
	$(BIN)/hfc-montage --cols $(N_FRAMES) --tile 256x256 -o $@ $(FRAMES) $(MASKS) $(DTS)
