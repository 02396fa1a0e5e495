# A recorded studio calibrated from its own images by COLMAP structure-from-motion instead of
# boards (CALIB_SOURCE=colmap): hfc-calib colmap sfm over one frame of every camera, one COLMAP
# camera per camXX folder. COLMAP's scale is arbitrary and the reconstruction stages assume
# metres: scale the model (hfc-calib convert) before running them, or calibrate with boards.
include $(HFC_ROOT)/sample_configs/studio-example.mk
CALIB_SOURCE := colmap
# The frame whose images are matched (a frame with texture in the background helps).
CALIB_COLMAP_FRAME ?= $(firstword $(FRAMES))
CALIB_COLMAP_OPTS ?= --matcher exhaustive
