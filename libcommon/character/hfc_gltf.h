/* The hifecap character file (glTF 2.0) and the general skinned-glTF loader.
 *
 * Writing: one .glb (binary glTF 2.0), or .gltf + .bin beside it when the name ends in .gltf.
 * The standard parts (triangulated mesh, skin, joints as nodes, texture as embedded PNG, morph
 * targets) open in Blender and three.js; everything a hifecap character holds beyond them
 * (polygon structure, DOFs and limits, the exact skin table, rigidity, embedded graph, landmarks,
 * blendshape CSR) is in documented extras (docs/formats.md, asset.extras.hifecap).
 * Reading one of our files back gives a character identical bit for bit (every array, every
 * double), except a texture that was not U8 / U16 (stored as 16-bit PNG).
 *
 * Reading any other skinned glTF 2.0 (.glb, or .gltf with external .bin files or data: URIs):
 * the first node with both a mesh and a skin becomes the character. Its joints are ordered
 * parents first (skin order kept where it allows), with one root: when the skin has several
 * roots their nearest common ancestor node is inserted as joint 0, or a synthetic identity
 * "hfc_root" when there is none. B_j = X * inverse(IBM_j), X the mesh node's world transform,
 * and the mesh is stored transformed by X, so that M_j = G_j * B_j^-1 is the identity at rest
 * and posing matches glTF skinning. Every joint gets 3 unlimited DOFs about its local x, y, z.
 * Weights are renormalised; a vertex without weight is bound to joint 0. Morph targets become
 * blendshapes; the base-colour texture of the first primitive's material is decoded. Animations
 * are not read.
 *
 * We parse glTF ourselves (cJSON) rather than through assimp 5.2, which drops the extras we
 * need and re-bakes node transforms, so the exact round trip would be lost.
 *
 * Errors: one message naming the file and the problem, e.g.
 *   "x.glb: no skin: hifecap needs a skinned mesh", "x.glb: truncated GLB (header says 900
 *   bytes, file has 512)", "x.glb: accessor 3 reaches beyond its bufferView",
 *   "x.glb: node graph has a cycle through node 4". */
#ifndef HFC_GLTF_H
#define HFC_GLTF_H

#include <stddef.h>
#include <stdint.h>

#include "character/hfc_character.h"

/* Version written in asset.extras.hifecap.version; readers accept 1 .. this. */
#define HFC_GLTF_FORMAT_VERSION 1

/* Reads a .glb or .gltf file (the content decides, not the extension). *out is owned by the
 * caller: hfc_character_free. The character passes hfc_character_validate. */
int hfc_gltf_read(const char *path, hfc_character **out);

/* Parses a glTF held in memory (GLB or JSON text; borrowed). External URIs are resolved
 * relative to base_dir; with base_dir NULL they are refused (fuzzing). label names the input in
 * messages. *out: caller frees with hfc_character_free. */
int hfc_gltf_parse(const void *data, size_t n, const char *label, const char *base_dir,
                   hfc_character **out);

/* Writes c (borrowed; validated first) atomically to path: .gltf writes path and <stem>.bin,
 * any other name one GLB file. */
int hfc_gltf_write(const char *path, const hfc_character *c);

/* Encodes c as GLB into *buf (caller frees with free()), *n bytes. label names c in messages. */
int hfc_gltf_encode_glb(const hfc_character *c, const char *label, uint8_t **buf, size_t *n);

#endif
