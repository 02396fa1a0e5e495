# A recorded studio calibrated from its own images by COLMAP structure-from-motion instead of
# boards (CALIB_SOURCE=colmap): hfc-calib colmap sfm over one frame of every camera, one COLMAP
# camera per camXX folder. The scale is COLMAP's arbitrary one unless CALIB_COLMAP_SCALE_M gives
# the true distance between the first two cameras' centres.
include $(HFC_ROOT)/sample_configs/studio-example.mk
CALIB_SOURCE := colmap
# The frame whose images are matched (a frame with texture in the background helps).
CALIB_COLMAP_FRAME ?= $(firstword $(FRAMES))
CALIB_COLMAP_OPTS ?= --matcher exhaustive
CALIB_COLMAP_SCALE_M ?=
