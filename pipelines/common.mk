# Shared definitions: the studio path make works with, the launcher, the camera/frame selection.
#
# make cannot name files whose paths contain spaces, so a STUDIO with spaces is reached through
# a link without spaces under $(HFC_BUILD_DIR)/studio-links/ (its name is a hash of the path);
# the tools write through the link into the real folder. S is the path the rules use.
ifneq ($(word 2,$(STUDIO)),)
  S := $(HFC_BUILD_DIR)/studio-links/$(shell printf '%s' '$(STUDIO)' | md5sum | cut -c1-16)
  $(shell mkdir -p '$(HFC_BUILD_DIR)/studio-links' '$(STUDIO)' && ln -sfn "$$(cd '$(STUDIO)' && pwd)" '$(S)')
else
  S := $(STUDIO)
endif

# LAUNCHER=local runs each recipe's tool here; LAUNCHER=slurm runs it through srun as a
# one-task job step (SRUN_OPTS adds srun options: --partition, --time, ...), so that make -j N
# spreads the work over a cluster. make itself runs on the submitting machine.
LAUNCHER ?= local
SRUN_OPTS ?=
SRUN_CPUS ?= 1
ifeq ($(LAUNCHER),slurm)
  RUN := srun --quiet --nodes=1 --ntasks=1 --cpus-per-task=$(SRUN_CPUS) $(SRUN_OPTS)
else ifeq ($(LAUNCHER),local)
  RUN :=
else
  $(error LAUNCHER must be local or slurm, not '$(LAUNCHER)')
endif

# CAM= and FRAME= narrow the per-image and per-frame stages to one item (FRAME=3 or 000003);
# per-frame stages still read every camera of that frame.
ifneq ($(CAM),)
  SEL_CAMERAS := $(filter $(CAM),$(CAMERAS))
  $(if $(SEL_CAMERAS),,$(error CAM=$(CAM) is not one of the cameras: $(strip $(CAMERAS))))
else
  SEL_CAMERAS := $(CAMERAS)
endif
ifneq ($(FRAME),)
  SEL_FRAMES := $(filter $(shell printf '%06d' '$(FRAME)' 2>/dev/null),$(FRAMES))
  $(if $(SEL_FRAMES),,$(error FRAME=$(FRAME) is not one of the frames: $(strip $(FRAMES))))
else
  SEL_FRAMES := $(FRAMES)
endif
VIEWS := $(foreach c,$(SEL_CAMERAS),$(foreach f,$(SEL_FRAMES),$(c)/$(f)))
SCAN_VIEWS := $(foreach c,$(CAMERAS),$(foreach f,$(SCAN_FRAMES),$(c)/$(f)))
# The scan views the per-image targets (masks, keypoints) run: none when FRAME= names a
# performance frame, the selected cameras' otherwise.
SEL_SCAN_VIEWS := $(if $(FRAME),,$(foreach c,$(SEL_CAMERAS),$(foreach f,$(SCAN_FRAMES),$(c)/$(f))))
# "000000 000003" -> "0,3" (the tools' --frames lists)
frame_list = $(shell printf '%s\n' $(1) | awk '{ printf "%s%d", (NR > 1 ? "," : ""), $$0 + 0 }')
