# A recorded studio, laid out as studios usually deliver it. Copy this file, edit the values,
# and run e.g.  make -f Makefile.pipeline CONFIG=my-studio.mk -j8 dataset
# Every variable can also be given on the command line (STUDIO=/data/take2 ...).

# The studio folder (docs/formats.md, "The studio folder layout"). It must hold
#   images/camXX/NNNNNN.png       the synchronised frames of every camera (camXX from cam00);
#   scan/images/camXX/NNNNNN.png  a few frames of the actor standing still in a rest pose (A-pose);
#   calib/                        the cameras (COLMAP text model or EasyMocap intri/extri.yml),
#                                 unless CALIB_SOURCE below makes them.
# Paths with spaces work.
STUDIO ?= /data/studio/take01

# No SYNTH_OPTS: nothing is rendered; the images are the studio's own.
SYNTH_OPTS :=

# The cameras (folder names under images/) and the frames to process (file names without .png).
CAMERAS ?= $(shell cd '$(STUDIO)/images' 2>/dev/null && ls -d cam[0-9]* 2>/dev/null)
FRAMES ?= $(shell cd '$(STUDIO)/images/$(firstword $(CAMERAS))' 2>/dev/null && ls *.png 2>/dev/null | sed 's/\.png$$//')
# The scan frames (under scan/images/camXX/); they make the template.
SCAN_FRAMES ?= $(shell cd '$(STUDIO)/scan/images/$(firstword $(CAMERAS))' 2>/dev/null && ls *.png 2>/dev/null | sed 's/\.png$$//')

# Worker threads per tool (0 = all cores). With make -j N, 1 is usually best.
THREADS ?= 1

# Where the cameras come from: given (the studio's calib/), boards (calibration-board sequences
# under CALIB_BOARDS), or colmap (structure-from-motion on the images; sample_configs/colmap-calib.mk).
CALIB_SOURCE ?= given
# For CALIB_SOURCE=boards: the board sequence (images/camXX/NNNNNN.png inside it), and the board.
CALIB_BOARDS ?= boards
CALIB_PATTERN ?= chessboard
CALIB_COLS ?= 9
CALIB_ROWS ?= 6
CALIB_SQUARE ?= 0.025
# The world frame: --world-board F (board of frame F) or --floor F (that board lies on the floor, Z up).
CALIB_WORLD_OPTS ?= --floor 0
CALIB_INTRINSICS_OPTS ?= --fix-aspect
CALIB_EXTRINSICS_OPTS ?=

# Keying options (hfc-key --help): e.g. --despill, --alpha for soft mattes.
KEY_OPTS ?=
# Distance transforms to the contour (what the silhouette loss reads).
DT_OPTS ?= --to contour
# OpenPose output folder to import, laid out as camXX/NNNNNN_keypoints.json (and scan/ inside it
# for the scan frames). Run OpenPose with --write_json into such folders first.
KEYPOINTS_FROM ?= /data/studio/take01-openpose
# Multi-view stereo engine: cpu (ours), hull (fast visual hull), colmap (needs COLMAP with CUDA).
MVS_ENGINE ?= cpu
MVS_OPTS ?=
# Points per Chamfer supervision cloud.
CHAMFER_POINTS ?= 8000
CHAMFER_OPTS ?=
# Template vertex count (the tracker's mesh).
TEMPLATE_VERTICES ?= 5000
TEMPLATE_OPTS ?=
# Skeleton template for rigging: cmu_mb, default (MakeHuman), body, or a skeleton JSON file.
RIG_SKELETON ?= cmu_mb
RIG_OPTS ?=
# The lighting fit needs posed meshes of the actor; a recorded studio gets them from tracking,
# so the stage is off here (set LIGHTING_MESHES=path/%06d.ply to fit from your own meshes).
LIGHTING_MESHES ?=
LIGHTING_ALBEDO ?=
LIGHTFIT_OPTS ?=
# Contact sheet of the demo target.
CONTACT_TILE ?= 128x128
CONTACT_FRAMES ?= $(firstword $(FRAMES))
# Cluster: LAUNCHER=slurm runs each tool through srun (SRUN_OPTS=--partition=gpu ...).
LAUNCHER ?= local
