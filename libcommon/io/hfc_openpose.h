/* OpenPose JSON keypoint frames ("000012_keypoints.json", one file per video frame).
 *
 * Layout read and written (OpenPose 1.3+, single line as OpenPose writes it):
 *   {"version":1.3,"people":[{"person_id":[-1],
 *     "pose_keypoints_2d":[x,y,c, ...], "face_keypoints_2d":[...],
 *     "hand_left_keypoints_2d":[...], "hand_right_keypoints_2d":[...],
 *     "pose_keypoints_3d":[], "face_keypoints_3d":[], "hand_left_keypoints_3d":[],
 *     "hand_right_keypoints_3d":[]}]}
 * Each 2-D array is flat (x, y, confidence) triplets: x, y in pixels (or whatever unit the file
 * uses), confidence in [0, 1], and (0, 0, 0) for a keypoint that was not detected.
 *
 * Validation (every rule is an error naming the file and the JSON path, e.g.
 * "000012_keypoints.json: people[0].pose_keypoints_2d has 74 values, expected 75 (BODY_25:
 * 25 x 3) or 54 (COCO: 18 x 3)"):
 *   - the file is at most HFC_OPENPOSE_MAX_BYTES, one JSON object, nothing after it;
 *   - "people" is an array of at most HFC_OPENPOSE_MAX_PEOPLE objects; "version", if present,
 *     is a number; a key appears at most once;
 *   - pose: 25 (BODY_25) or 18 (COCO) points, the same model for every person of the frame;
 *     face: 70 points; each hand: 21 points; an empty or missing array means "part not present";
 *   - every value is a JSON number that is finite as a float (cJSON turns 1e999 into inf: rejected;
 *     strings such as "nan" are not numbers: rejected);
 *   - confidence in [0, 1 + 1e-6]; values in (1, 1 + 1e-6] (float noise) are stored as 1;
 *   - "person_id" is an integer or an array of one integer (missing or [] -> -1);
 *   - the 3-D arrays must be empty or missing: 3-D keypoints are not supported (rejected, rather
 *     than silently dropped on a rewrite). Other keys are ignored.
 * The OpenPose < 1.2 names "pose_keypoints", "face_keypoints", "hand_left_keypoints" and
 * "hand_right_keypoints" are read as aliases of the _2d names.
 *
 * Numbers are written with the fewest significant digits (at most 9) that read back to the
 * same float, so read(write(frame)) is bit-exact. Number formatting assumes the C locale (tools
 * never call setlocale). Writing is atomic (core/hfc_atomic.h). */
#ifndef HFC_OPENPOSE_H
#define HFC_OPENPOSE_H

#include <stddef.h>
#include <stdint.h>

#define HFC_OPENPOSE_BODY25_POINTS 25
#define HFC_OPENPOSE_COCO_POINTS 18
#define HFC_OPENPOSE_FACE_POINTS 70
#define HFC_OPENPOSE_HAND_POINTS 21
/* Largest file read: 1000 people at full precision are about 6 MiB; the cJSON tree of a
 * hostile file of many tiny numbers is ~30x its size, so the cap also bounds memory. */
#define HFC_OPENPOSE_MAX_BYTES ((size_t)16 << 20)
#define HFC_OPENPOSE_MAX_PEOPLE 1000
/* Tolerance above 1 for a confidence (float noise of the network output). */
#define HFC_OPENPOSE_CONFIDENCE_SLACK 1e-6

typedef struct hfc_openpose_keypoint {
  float x, y, confidence;
} hfc_openpose_keypoint;

/* Index of a part in hfc_openpose_person.present. */
typedef enum hfc_openpose_part {
  HFC_OPENPOSE_POSE = 0,
  HFC_OPENPOSE_FACE = 1,
  HFC_OPENPOSE_HAND_LEFT = 2,
  HFC_OPENPOSE_HAND_RIGHT = 3,
  HFC_OPENPOSE_N_PARTS = 4
} hfc_openpose_part;

/* One person. Arrays of absent parts, and pose[n_pose_points..24], are all zero. */
typedef struct hfc_openpose_person {
  int32_t person_id;                 /* -1 when OpenPose did not track people */
  int32_t n_pose_points;             /* 25 (BODY_25) or 18 (COCO) when present[POSE], else 0 */
  int present[HFC_OPENPOSE_N_PARTS]; /* 1 when the file's array was non-empty */
  hfc_openpose_keypoint pose[HFC_OPENPOSE_BODY25_POINTS];
  hfc_openpose_keypoint face[HFC_OPENPOSE_FACE_POINTS];
  hfc_openpose_keypoint hand_left[HFC_OPENPOSE_HAND_POINTS];
  hfc_openpose_keypoint hand_right[HFC_OPENPOSE_HAND_POINTS];
} hfc_openpose_person;

typedef struct hfc_openpose_frame {
  int32_t n_people;
  hfc_openpose_person *people; /* n_people entries in file order, owned by the frame */
} hfc_openpose_frame;

/* New frame of n_people (0..HFC_OPENPOSE_MAX_PEOPLE) absent people with person_id -1.
 * *out is owned by the caller: hfc_openpose_frame_free. */
int hfc_openpose_frame_create(int32_t n_people, hfc_openpose_frame **out);
/* NULL is a no-op. */
void hfc_openpose_frame_free(hfc_openpose_frame *frame);

/* Reads and validates path. *out is owned by the caller (hfc_openpose_frame_free); NULL on
 * failure. Errors: HFC_ENOENT (missing), HFC_EIO, HFC_EFORMAT (not JSON, wrong layout),
 * HFC_ERANGE (a value out of range), HFC_EMISMATCH (mixed body models). */
int hfc_openpose_read(const char *path, hfc_openpose_frame **out);
/* Parses n bytes of data (need not be NUL-terminated); `label` names the data in messages
 * (a file name). Same rules and ownership as hfc_openpose_read. */
int hfc_openpose_parse(const void *data, size_t n, const char *label, hfc_openpose_frame **out);

/* Checks a frame against the rules above (the writer calls it); label names it in messages. */
int hfc_openpose_frame_check(const hfc_openpose_frame *frame, const char *label);
/* Formats frame as OpenPose JSON text ending in a newline. *text is NUL-terminated, *n its
 * length; the caller frees *text with free(). */
int hfc_openpose_format(const hfc_openpose_frame *frame, const char *label, char **text, size_t *n);
/* Checks, formats and writes frame to path atomically. */
int hfc_openpose_write(const char *path, const hfc_openpose_frame *frame);

/* Sets every keypoint with confidence < min_confidence to (0, 0, 0), OpenPose's "not
 * detected". Present flags are kept. Returns the number of keypoints zeroed (>= 0; keypoints
 * already (0, 0, 0) do not count). A NaN threshold does nothing. */
int64_t hfc_openpose_zero_below(hfc_openpose_frame *frame, float min_confidence);
/* Sum of the pose confidences: the score by which hfc_openpose_keep_top ranks people. */
double hfc_openpose_person_score(const hfc_openpose_person *person);
/* Keeps the n_keep people with the highest score (ties: the earlier person wins), in their
 * original order. n_keep >= n_people keeps everyone. Returns the number removed or a
 * negative status (n_keep < 0). */
int hfc_openpose_keep_top(hfc_openpose_frame *frame, int32_t n_keep);

/* Joint names, borrowed static strings; NULL for an index out of range.
 * BODY_25: Nose, Neck, RShoulder, RElbow, RWrist, LShoulder, LElbow, LWrist, MidHip, RHip,
 *   RKnee, RAnkle, LHip, LKnee, LAnkle, REye, LEye, REar, LEar, LBigToe, LSmallToe, LHeel,
 *   RBigToe, RSmallToe, RHeel.
 * COCO (18): as BODY_25 without MidHip and the feet: Nose, Neck, RShoulder, RElbow, RWrist,
 *   LShoulder, LElbow, LWrist, RHip, RKnee, RAnkle, LHip, LKnee, LAnkle, REye, LEye, REar, LEar.
 * Hand (21): Wrist, Thumb1..4, Index1..4, Middle1..4, Ring1..4, Pinky1..4 (1 = nearest the
 *   palm, 4 = tip).
 * Face (70): the 68 iBUG / Multi-PIE landmarks and 2 pupils, named by region and position:
 *   Jaw0..16 (0-16, from the subject's right ear to the left), RBrow0..4 (17-21),
 *   LBrow0..4 (22-26), NoseBridge0..3 (27-30), NoseBase0..4 (31-35), REye0..5 (36-41),
 *   LEye0..5 (42-47), MouthOuter0..11 (48-59), MouthInner0..7 (60-67), RPupil (68),
 *   LPupil (69). "R"/"L" are the subject's right and left (the image's left and right). */
const char *hfc_openpose_body25_name(int idx);
const char *hfc_openpose_coco_name(int idx);
const char *hfc_openpose_hand_name(int idx);
const char *hfc_openpose_face_name(int idx);
/* Name of joint idx for a body model of n_points (25 or 18); NULL otherwise. */
const char *hfc_openpose_pose_name(int n_points, int idx);
/* JSON key of a part ("pose_keypoints_2d"...); NULL out of range. */
const char *hfc_openpose_part_key(hfc_openpose_part part);

#endif
