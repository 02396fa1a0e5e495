#!/bin/sh
# PyTorch parity of the nn core (issue 8, acceptance criterion 2): ResNet-18 and the U-Net, with
# identical weights and inputs exchanged through safetensors, must give the same forward output
# (train mode), every parameter gradient and the updated running statistics within a relative
# error of 1e-4, for each convolution backend.
#
# Relative error of a tensor: max|ours - torch| / max|torch| (the largest absolute difference,
# scaled by the largest PyTorch magnitude of that tensor). The worst tensor of each group is
# printed; the verdict is over every tensor.
#
# Defaults: 64x64 input, batch 2, ResNet-18 (width 64, 30 outputs), U-Net depth 3 (base 32,
# 32 maps, batch norm). At 128x128 with a depth-4 U-Net the problem itself is ill-conditioned
# in float32 (a value near a ReLU/max-pool switch point flips for a 1e-6 change of the input;
# PyTorch float32 differs from PyTorch float64 by up to 1.3e-2 there): docs/nn.md.
#
#   bench/torch_parity.sh [--hfc-nn PATH] [--size N] [--unet-depth D] [--tol T] [--keep DIR]
# Exit 0 when all pass, 1 on a failure, 77 when python3-torch is missing (it is installed only
# for the benches; the build and the tests never need it).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
hfcnn="$root/build/bin/hfc-nn"
size=64
tol=1e-4
depth=3
keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --hfc-nn) hfcnn="$2"; shift 2 ;;
    --size) size="$2"; shift 2 ;;
    --tol) tol="$2"; shift 2 ;;
    --unet-depth) depth="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "torch_parity.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
py=""
for c in ${PYTHON:-} python3 /usr/bin/python3; do
  if "$c" -c "import torch" >/dev/null 2>&1; then py="$c"; break; fi
done
if [ -z "$py" ]; then
  echo "torch_parity.sh: python3-torch is not installed (apt-get install python3-torch); skipping" >&2
  exit 77
fi
[ -x "$hfcnn" ] || { echo "torch_parity.sh: $hfcnn: not built (cmake --build build)" >&2; exit 1; }
if [ -n "$keep" ]; then mkdir -p "$keep"; tmp="$keep"; else
  tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT; fi
nncfg="$py $here/nncfg_torch.py"
backends="ref"
printf 'input c=1 h=4 w=4\nconv out=1 k=1 backend=dnnl\n' > "$tmp/probe.cfg"
if "$hfcnn" init "$tmp/probe.cfg" -o "$tmp/probe.safetensors" 2>/dev/null; then
  backends="ref dnnl"
else
  echo "torch_parity.sh: this build has no oneDNN backend; checking ref only" >&2
fi
status=0
run_net() { # name, config options...
  name=$1; shift
  cfg="$tmp/$name.cfg"
  "$hfcnn" config "$@" --size "${size}x${size}" -o "$cfg"
  "$hfcnn" init "$cfg" --seed 7 -o "$tmp/$name.w.safetensors"
  $nncfg inputs "$cfg" "$tmp/$name.w.safetensors" "$tmp/$name.in.safetensors" --batch 2 --seed 3
  $nncfg parity "$cfg" "$tmp/$name.in.safetensors" "$tmp/$name.torch.safetensors"
  for be in $backends; do
    "$hfcnn" run "$cfg" --weights "$tmp/$name.in.safetensors" --backend "$be" \
      -o "$tmp/$name.$be.safetensors"
    echo "$name (${size}x${size}, batch 2), backend $be:"
    if $nncfg compare "$cfg" "$tmp/$name.$be.safetensors" "$tmp/$name.torch.safetensors" \
      --tol "$tol"; then :; else status=1; fi
  done
}
run_net resnet18 --resnet 18 --outputs 30
run_net unet --unet --depth "$depth" --base 32 --out 32
[ $status -eq 0 ] && echo "torch_parity: PASS" || echo "torch_parity: FAIL"
exit $status
