#!/bin/bash
# Our safetensors files against a 20-line standard-library Python reader (struct + json), as the
# PyTorch parity bench reads them; and a file written by Python read by hfc-safetensors.
# Skipped (77) without python3.
. "$(dirname "$0")/lib.sh"
command -v python3 >/dev/null 2>&1 || { echo "no python3: skipped"; exit 77; }
ST=$(tool hfc-safetensors)

# Python writes tensors unsorted, with an unpadded header.
python3 - "$T/py.safetensors" <<'PY' || fail "python writer"
import json, struct, sys
ts = [("w.f32", "F32", [2, 3], struct.pack("<6f", 1.5, -2.25, 3.0, 0.1, -0.0, 1e-30)),
      ("a.i64", "I64", [3], struct.pack("<3q", -9007199254740993, 7, 2**62)),
      ("m.f64", "F64", [2], struct.pack("<2d", 3.141592653589793, -1e300)),
      ("z.u8", "U8", [4], bytes([0, 1, 128, 255]))]
hdr, off, data = {"__metadata__": {"step": "42", "format": "pt"}}, 0, b""
for name, dt, shape, raw in ts:
    hdr[name] = {"dtype": dt, "shape": shape, "data_offsets": [off, off + len(raw)]}
    off += len(raw); data += raw
h = json.dumps(hdr).encode()
open(sys.argv[1], "wb").write(struct.pack("<Q", len(h)) + h + data)
PY

expect_ok "$ST" --values "$T/py.safetensors" -o "$T/ours.safetensors"
grep -qx 'meta step 42' "$LAST_STDOUT" && pass || fail "metadata line: $(cat "$LAST_STDOUT")"
grep -qx 'tensor a.i64 I64 \[3\] : -9007199254740993 7 4611686018427387904' "$LAST_STDOUT" && pass || fail "i64 values: $(cat "$LAST_STDOUT")"
grep -qx 'tensor w.f32 F32 \[2,3\] : 1.5 -2.25 3 0.10000000149011612 -0 1.0000000031710769e-30' "$LAST_STDOUT" && pass || fail "f32 values: $(cat "$LAST_STDOUT")"
grep -qx 'tensor m.f64 F64 \[2\] : 3.1415926535897931 -1.0000000000000001e+300' "$LAST_STDOUT" && pass || fail "f64 values: $(cat "$LAST_STDOUT")"

# The standard-library reader: layout rules and bit-exact values.
python3 - "$T/ours.safetensors" "$T/py.safetensors" <<'PY' && pass || fail "python reader rejected our file"
import json, struct, sys
def read(path):
    b = open(path, "rb").read()
    n, = struct.unpack("<Q", b[:8])
    hdr = json.loads(b[8:8 + n].decode("utf-8"))
    meta = hdr.pop("__metadata__", {})
    buf = b[8 + n:]
    spans = sorted((v["data_offsets"][0], v["data_offsets"][1], k) for k, v in hdr.items())
    pos = 0
    for s, e, k in spans:
        assert s == pos, (k, s, pos)
        pos = e
    assert pos == len(buf)
    return b, n, hdr, meta, {k: buf[v["data_offsets"][0]:v["data_offsets"][1]] for k, v in hdr.items()}
b, n, hdr, meta, data = read(sys.argv[1])
_, _, hdr0, meta0, data0 = read(sys.argv[2])
assert n % 8 == 0 and b[8:8 + n].decode().rstrip(" ").endswith("}"), "header not space-padded to 8"
assert meta == meta0 and data == data0, "values differ"
assert all(hdr[k]["shape"] == hdr0[k]["shape"] and hdr[k]["dtype"] == hdr0[k]["dtype"] for k in hdr0)
order = [k for _, _, k in sorted((v["data_offsets"][0], 0, k) for k, v in hdr.items())]
assert order == ["a.i64", "m.f64", "w.f32", "z.u8"], order  # alignment descending, then name
assert list(json.loads(b[8:8 + n])) [0] == "__metadata__"
PY

# Bad input: one stderr line naming the file; no output written, an existing one untouched.
head -c 60 "$T/ours.safetensors" > "$T/trunc.safetensors"
expect_fail "^hfc-safetensors: .*trunc.safetensors: .*(beyond|truncated)" "$ST" "$T/trunc.safetensors" -o "$T/new.safetensors"
[ ! -e "$T/new.safetensors" ] && pass || fail "output created for a bad input"
echo keep > "$T/old.safetensors"
expect_fail "trunc.safetensors" "$ST" "$T/trunc.safetensors" -o "$T/old.safetensors"
[ "$(cat "$T/old.safetensors")" = keep ] && pass || fail "existing output changed"
printf '\x08\0\0\0\0\0\0\0{"a": 1}' > "$T/badjson.safetensors"
expect_fail "badjson.safetensors: header is not a JSON object|badjson.safetensors: tensor" "$ST" "$T/badjson.safetensors"
expect_fail "usage|argument" "$ST"
finish
