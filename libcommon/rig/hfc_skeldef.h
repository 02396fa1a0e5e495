/* Skeleton definitions for hfc-rig: a joint hierarchy with DOFs and limits whose rest positions
 * may be left to fitting (hfc_skelfit.h). The JSON form (docs/rig.md):
 *
 *   {
 *     "format": "hifecap-skeleton", "version": 1, "name": "body", "units": "m",
 *     "joints": [
 *       {"name": "pelvis", "parent": null, "head": [0, 0.95, 0]},
 *       {"name": "spine", "parent": "pelvis", "head": [0, 1.05, 0], "tail": [0, 1.3, 0],
 *        "rotation": [1,0,0, 0,1,0, 0,0,1],
 *        "dofs": [{"axis": [1, 0, 0], "lo": -30, "hi": 60}, {"axis": "y"}, ...]}
 *     ]
 *   }
 *
 *   - joints are listed parents first; exactly one root (parent null), names unique, at most
 *     HFC_CHARACTER_NAME_MAX - 1 bytes;
 *   - head: rest origin in world units; optional (a template to be fitted). tail: optional end
 *     of the joint's bone (bone heat uses head -> tail when present, else head -> each child);
 *   - rotation: the joint frame's rest orientation in world (row-major 3x3 rotation, columns are
 *     the local axes); optional, identity (world-aligned frames) when absent;
 *   - dofs: rotations about axes of the joint's own frame, applied in order (hfc_character.h);
 *     axis is a 3-vector (normalised on reading) or "x" / "y" / "z"; lo / hi in DEGREES,
 *     optional (unlimited), lo <= hi. At most HFC_SKELDEF_MAX_DOFS per joint.
 * Unknown keys are ignored (comments can go in "_comment"). */
#ifndef HFC_SKELDEF_H
#define HFC_SKELDEF_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"

#define HFC_SKELDEF_MAX_DOFS 6
#define HFC_SKELDEF_MAX_JOINTS 4096

typedef struct hfc_skeldef_joint {
  char name[HFC_CHARACTER_NAME_MAX];
  int32_t parent; /* index, -1 for the root; parent < own index */
  int has_head, has_tail, has_rotation;
  double head[3], tail[3];
  double rotation[9]; /* row-major; identity when !has_rotation */
  uint32_t n_dofs;
  hfc_dof dofs[HFC_SKELDEF_MAX_DOFS]; /* radians in memory */
} hfc_skeldef_joint;

typedef struct hfc_skeldef {
  char name[HFC_CHARACTER_NAME_MAX];
  size_t n_joints;
  hfc_skeldef_joint *joints; /* [n_joints], owned */
} hfc_skeldef;

void hfc_skeldef_free(hfc_skeldef *d);
int hfc_skeldef_clone(const hfc_skeldef *d, hfc_skeldef **out);
/* Index of the joint called name, or -1. */
int32_t hfc_skeldef_find(const hfc_skeldef *d, const char *name);

/* Parses the JSON form held in memory (need not be NUL-terminated). label names the input in
 * messages: "body.json: joint 3 ('knee.L'): parent 'hip.X' is not an earlier joint".
 * *out: caller frees with hfc_skeldef_free. */
int hfc_skeldef_parse(const void *buf, size_t n, const char *label, hfc_skeldef **out);
int hfc_skeldef_read(const char *path, hfc_skeldef **out);
/* The JSON form (NUL-terminated, caller frees with free()); parse(encode(d)) == d up to the
 * degree conversion of limits (%.17g throughout). */
int hfc_skeldef_encode(const hfc_skeldef *d, char **json);
/* Writes the JSON form atomically. */
int hfc_skeldef_write(const char *path, const hfc_skeldef *d);

/* Definition of an existing skeleton (rest heads and rotations from B_j, DOFs copied); tails
 * [3 * n_joints] may be NULL (none) and an entry with NaN x means none. */
int hfc_skeldef_from_skeleton(const hfc_skeleton *s, const double *tails, const char *name,
                              hfc_skeldef **out);
/* The character skeleton of a definition whose every joint has a head: B_j = [R_j | head_j],
 * rest_local_j = B_parent^-1 B_j. *tails [3 * n_joints] receives the tails (NaN x where none;
 * caller frees with free()); tails may be NULL. HFC_EINVAL naming the first joint without a
 * head. out is overwritten (not freed first). */
int hfc_skeldef_to_skeleton(const hfc_skeldef *d, const char *label, hfc_skeleton *out,
                            double **tails);

/* Built-in templates by name:
 *   "body"    our body skeleton: 27 body DOFs (spine 3, neck 2, per side shoulder 3, elbow 1,
 *             wrist 2, hip 3, knee 1, ankle 1) plus 4 DOFs per finger (20 per hand), with
 *             template positions of a 1.75 m figure in an A-pose (the JSON of
 *             sample_configs/skeleton_body.json, built in);
 *   "cmu_mb", "default", "default_no_toes", "game_engine"
 *             MakeHuman's rigs with their joint positions on the MakeHuman base mesh, frames,
 *             3 DOFs per joint and the bones' tails, read from makehuman_dir (the asset folder of
 *             hfc_makehuman.h) in metres (unit scale 0.1).
 * makehuman_dir may be NULL for "body". */
int hfc_skeldef_builtin(const char *name, const char *makehuman_dir, hfc_skeldef **out);
/* 1 when name is a built-in template. */
int hfc_skeldef_is_builtin(const char *name);
/* The JSON text of the "body" template (borrowed, static). */
const char *hfc_skeldef_body_json(void);

#endif
