#!/bin/bash
# hfc-nn: config / init / run / bench, and bad input (bad config line, a weights file missing a
# parameter or with a wrong shape, a truncated file, a NaN input): one stderr line naming the
# file, no output created, an existing output untouched. Needs python3 (standard library only)
# to add the input tensors to a weights file; skipped (77) without it.
. "$(dirname "$0")/lib.sh"
command -v python3 >/dev/null 2>&1 || { echo "no python3: skipped"; exit 77; }
NN=$(tool hfc-nn)
ST=$(tool hfc-safetensors)

# Usage.
expect_ok "$NN" --help
grep -q "config" "$LAST_STDOUT" && grep -q "bench" "$LAST_STDOUT" && pass || fail "help lists commands"
"$NN" frobnicate >/dev/null 2>&1; [ $? -eq 2 ] && pass || fail "unknown command exits 2"
expect_ok "$NN" run --help
grep -q "Example\|example" "$LAST_STDOUT" && pass || fail "run --help has an example"
expect_fail "^hfc-nn config: .*18, 34 or 50" "$NN" config --resnet 20 -o "$T/x.cfg"
expect_fail "^hfc-nn config: .*--size" "$NN" config --resnet 18 --size 12by12 -o "$T/x.cfg"
expect_fail "^hfc-nn config: .*one of --resnet and --unet" "$NN" config -o "$T/x.cfg"
assert_no_file "$T/x.cfg"

# config + init.
expect_ok "$NN" config --resnet 18 --width 8 --outputs 4 --size 32x32 -o "$T/r.cfg"
grep -q "^conv name=conv1 " "$T/r.cfg" && pass || fail "config has conv1: $(head -3 "$T/r.cfg")"
grep -q "^input c=3 h=32 w=32" "$T/r.cfg" && pass || fail "config input line"
expect_ok "$NN" init "$T/r.cfg" --seed 5 -o "$T/r.w.safetensors"
expect_ok "$ST" "$T/r.w.safetensors"
[ "$(grep -c '^tensor ' "$LAST_STDOUT")" -eq 122 ] && pass || fail "122 state_dict entries"
grep -qx 'tensor bn1.num_batches_tracked I64 \[\]' "$LAST_STDOUT" && pass || fail "num_batches_tracked I64 scalar"
grep -qx 'tensor fc.weight F32 \[4,64\]' "$LAST_STDOUT" && pass || fail "fc.weight shape"
# The same seed gives the same file; PyTorch's bound 1/sqrt(fan_in) holds.
expect_ok "$NN" init "$T/r.cfg" --seed 5 -o "$T/r.w2.safetensors"
cmp -s "$T/r.w.safetensors" "$T/r.w2.safetensors" && pass || fail "init is deterministic"
expect_ok "$ST" --values "$T/r.w.safetensors"
grep '^tensor fc.weight ' "$LAST_STDOUT" | tr ' ' '\n' | tail -n +6 | awk '
  { v = $1 < 0 ? -$1 : $1; if (v > m) m = v } END { exit !(m <= 0.125 && m > 0.1) }' \
  && pass || fail "fc.weight within U(+-1/sqrt(64))"

# Inputs (python, standard library): input {2,3,32,32} and dy {2,4}; variants for bad input.
mk() { # mode in out
python3 - "$@" <<'PY'
import json, struct, sys, math, random
mode, src, dst = sys.argv[1:4]
b = open(src, "rb").read()
n, = struct.unpack("<Q", b[:8])
hdr = json.loads(b[8:8 + n]); hdr.pop("__metadata__", None)
buf = b[8 + n:]
ts = {k: (v["dtype"], v["shape"], buf[v["data_offsets"][0]:v["data_offsets"][1]]) for k, v in hdr.items()}
r = random.Random(1)
x = [r.gauss(0, 1) for _ in range(2 * 3 * 32 * 32)]
if mode == "nan": x[17] = math.nan
ts["input"] = ("F32", [2, 3, 32, 32], struct.pack("<%df" % len(x), *x))
ts["dy"] = ("F32", [2, 4], struct.pack("<8f", *[r.gauss(0, 1) for _ in range(8)]))
if mode == "missing": del ts["layer3.1.bn2.bias"]
if mode == "shape": ts["fc.weight"] = ("F32", [64, 4], ts["fc.weight"][2])
h, off, data = {}, 0, b""
for k, (dt, sh, raw) in ts.items():
    h[k] = {"dtype": dt, "shape": sh, "data_offsets": [off, off + len(raw)]}; off += len(raw); data += raw
hb = json.dumps(h).encode()
open(dst, "wb").write(struct.pack("<Q", len(hb)) + hb + data)
PY
}
for m in good nan missing shape; do mk $m "$T/r.w.safetensors" "$T/in.$m.safetensors" || fail "python $m"; done
head -c 5000 "$T/in.good.safetensors" > "$T/in.trunc.safetensors"

expect_ok "$NN" run "$T/r.cfg" --weights "$T/in.good.safetensors" -o "$T/out.safetensors"
expect_ok "$ST" --values "$T/out.safetensors"
grep -q '^tensor output F32 \[2,4\] : ' "$LAST_STDOUT" && pass || fail "output tensor"
grep -q '^tensor grad.conv1.weight F32 \[8,3,7,7\]' "$LAST_STDOUT" && pass || fail "conv1 gradient"
grep -q '^tensor grad.bn1.running_mean' "$LAST_STDOUT" && fail "a gradient of a buffer" || pass
grep -q '^tensor state.layer4.1.bn2.running_var F32 \[64\]' "$LAST_STDOUT" && pass || fail "running stats"
[ "$(grep -c '^tensor grad\.' "$LAST_STDOUT")" -eq 62 ] && pass || fail "62 trainable gradients"
# fc.bias gradient = sum over the batch of dy (dy is all the network sees at fc).
python3 - "$T/in.good.safetensors" "$LAST_STDOUT" <<'PY' && pass || fail "fc.bias gradient = sum of dy"
import json, struct, sys
b = open(sys.argv[1], "rb").read(); n, = struct.unpack("<Q", b[:8]); h = json.loads(b[8:8 + n])
o = h["dy"]["data_offsets"]; dy = struct.unpack("<8f", b[8 + n + o[0]:8 + n + o[1]])
line = [l for l in open(sys.argv[2]) if l.startswith("tensor grad.fc.bias ")][0]
g = [float(v) for v in line.split(":")[1].split()]
want = [dy[j] + dy[4 + j] for j in range(4)]
assert max(abs(a - c) for a, c in zip(g, want)) < 1e-6, (g, want)
PY
expect_ok "$NN" run "$T/r.cfg" --weights "$T/in.good.safetensors" --eval --backend ref -o "$T/eval.safetensors"
cmp -s "$T/out.safetensors" "$T/eval.safetensors" && fail "eval equals train" || pass

# Bad input: one line naming the file, existing output untouched, no temp files.
snapshot "$T/out.safetensors"
printf 'input c=3 h=8 w=8\nconv out=x k=3\n' > "$T/bad.cfg"
expect_fail "^hfc-nn run: .*bad.cfg:2: .*out=x" "$NN" run "$T/bad.cfg" --weights "$T/in.good.safetensors" -o "$T/out.safetensors"
expect_fail "^hfc-nn run: .*in.missing.safetensors: .*layer3.1.bn2.bias" "$NN" run "$T/r.cfg" --weights "$T/in.missing.safetensors" -o "$T/out.safetensors"
expect_fail "^hfc-nn run: .*in.shape.safetensors: .*fc.weight.*shape" "$NN" run "$T/r.cfg" --weights "$T/in.shape.safetensors" -o "$T/out.safetensors"
expect_fail "^hfc-nn run: .*in.trunc.safetensors: " "$NN" run "$T/r.cfg" --weights "$T/in.trunc.safetensors" -o "$T/out.safetensors"
expect_fail "^hfc-nn run: .*in.nan.safetensors: .*input.*non-finite" "$NN" run "$T/r.cfg" --weights "$T/in.nan.safetensors" -o "$T/out.safetensors"
expect_fail "^hfc-nn run: .*nowhere.safetensors: " "$NN" run "$T/r.cfg" --weights "$T/nowhere.safetensors" -o "$T/out.safetensors"
expect_fail "^hfc-nn init: .*bad.cfg:2: " "$NN" init "$T/bad.cfg" -o "$T/bad.safetensors"
expect_fail "^hfc-nn bench: .*bad.cfg:2: " "$NN" bench "$T/bad.cfg" --steps 1
assert_unchanged "$T/out.safetensors"
assert_no_file "$T/bad.safetensors"
assert_no_temp "$T"

# bench: both backends, training and inference, a small U-Net, the profile.
expect_ok "$NN" config --unet --depth 2 --base 4 --out 2 --size 16x16 -o "$T/u.cfg"
grep -q '^concat ' "$T/u.cfg" && pass || fail "U-Net config has concat"
expect_ok "$NN" bench "$T/u.cfg" --batch 2 --steps 2 --threads 1 --backend ref --profile
grep -Eq '^train_s=[0-9.]+$' "$LAST_STDOUT" && pass || fail "train_s line: $(cat "$LAST_STDOUT")"
grep -Eq '^peak_rss_mb=[0-9.]+$' "$LAST_STDOUT" && pass || fail "peak_rss_mb line"
grep -q '^profile conv ' "$LAST_STDOUT" && grep -q '^profile bn ' "$LAST_STDOUT" && pass || fail "profile lines"
expect_ok "$NN" bench "$T/r.cfg" --batch 1 --steps 2 --infer
grep -Eq '^infer_s=[0-9.]+$' "$LAST_STDOUT" && pass || fail "infer_s line"
expect_fail "^hfc-nn bench: " "$NN" bench "$T/r.cfg" --backend cuda
finish
