#!/bin/sh
# Speed of the nn core against PyTorch CPU (issue 8, acceptance criterion 4), same architecture
# (our config text, built in torch by bench/nncfg_torch.py), batch, input size and thread count:
#   - training step (zero_grad, forward in train mode, MSE, backward, Adam) of ResNet-18
#     (width 64, 30 outputs) at 128x128, batch 8;
#   - training step of the U-Net (depth 4, base 32, 32 maps, batch norm) at 256x256, batch 2;
#   - inference (eval-mode forward) of that ResNet-18, batch 1.
# Each case runs ours and PyTorch alternately, --repeats times, in fresh processes; the best
# time of each side is kept (the least disturbed by other load) and the ratio is ours/PyTorch.
# Peak memory is each process's maximum resident set (getrusage), the largest over the repeats.
# The load average is printed before and after: on a shared machine the numbers move with it.
# The last line is exactly
#   train_ratio_resnet18=X train_ratio_unet=Y infer_ratio_resnet18=Z
#
#   bench/nn.sh [--threads T (2)] [--repeats R (3)] [--steps S (5)] [--hfc-nn PATH] [--profile]
# Exit 77 when python3-torch is missing.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
hfcnn="$root/build/bin/hfc-nn"
threads=2
repeats=3
steps=5
profile=""
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --repeats) repeats="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    --hfc-nn) hfcnn="$2"; shift 2 ;;
    --profile) profile="--profile"; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "nn.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
py=""
for c in ${PYTHON:-} python3 /usr/bin/python3; do
  if "$c" -c "import torch" >/dev/null 2>&1; then py="$c"; break; fi
done
if [ -z "$py" ]; then
  echo "nn.sh: python3-torch is not installed (apt-get install python3-torch); skipping" >&2
  exit 77
fi
[ -x "$hfcnn" ] || { echo "nn.sh: $hfcnn: not built (cmake --build build)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OMP_NUM_THREADS="$threads"
"$hfcnn" config --resnet 18 --outputs 30 --size 128x128 -o "$tmp/resnet18.cfg"
"$hfcnn" config --unet --depth 4 --base 32 --out 32 --size 256x256 -o "$tmp/unet.cfg"
echo "nn.sh: threads $threads, repeats $repeats, $steps timed steps (after 2 warm-up) per run, OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-unset}"
echo "nn.sh: $(nproc) cores; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"

field() { sed -n "s/^$1=//p" "$2" | head -n 1; }
best() { awk -v a="$1" -v b="$2" 'BEGIN { if (a == "" || b + 0 < a + 0) print b; else print a }'; }
most() { awk -v a="$1" -v b="$2" 'BEGIN { if (a == "" || b + 0 > a + 0) print b; else print a }'; }

# case: label, config, batch, mode (train|infer); sets ratio
bench_case() {
  label=$1 cfg=$2 batch=$3 mode=$4
  flag=""; key=train_s
  [ "$mode" = infer ] && flag="--infer" && key=infer_s
  ours_t="" torch_t="" ours_m="" torch_m=""
  r=1
  while [ "$r" -le "$repeats" ]; do
    "$hfcnn" bench "$cfg" --batch "$batch" --steps "$steps" --threads "$threads" $flag \
      > "$tmp/ours.txt"
    $py "$here/nncfg_torch.py" bench "$cfg" --batch "$batch" --steps "$steps" \
      --threads "$threads" $flag > "$tmp/torch.txt"
    ours_t=$(best "$ours_t" "$(field $key "$tmp/ours.txt")")
    torch_t=$(best "$torch_t" "$(field $key "$tmp/torch.txt")")
    ours_m=$(most "$ours_m" "$(field peak_rss_mb "$tmp/ours.txt")")
    torch_m=$(most "$torch_m" "$(field peak_rss_mb "$tmp/torch.txt")")
    r=$((r + 1))
  done
  ratio=$(awk -v a="$ours_t" -v b="$torch_t" 'BEGIN { printf "%.3f", a / b }')
  printf '%-34s ours %8.4f s  torch %8.4f s  ratio %s   peak RSS ours %7.1f MB  torch %7.1f MB\n' \
    "$label" "$ours_t" "$torch_t" "$ratio" "$ours_m" "$torch_m"
  if [ -n "$profile" ]; then
    "$hfcnn" bench "$cfg" --batch "$batch" --steps "$steps" --threads "$threads" $flag --profile \
      | grep '^profile' | sed 's/^/  /'
  fi
}
bench_case "resnet18 train 128x128 batch 8" "$tmp/resnet18.cfg" 8 train
r18=$ratio
bench_case "unet train 256x256 batch 2" "$tmp/unet.cfg" 2 train
un=$ratio
bench_case "resnet18 infer 128x128 batch 1" "$tmp/resnet18.cfg" 1 infer
inf=$ratio
echo "nn.sh: load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "train_ratio_resnet18=$r18 train_ratio_unet=$un infer_ratio_resnet18=$inf"
