#!/usr/bin/env python3
"""PyTorch side of the nn benches: builds a torch model from a hifecap network config
(docs/formats.md, "Network config"), so that both sides run the same architecture by
construction, and reads/writes safetensors with the standard library only (struct + json), to
show that our files follow the published layout.

Used by bench/torch_parity.sh and bench/nn.sh; not needed by the build or the tests.

  nncfg_torch.py parity CONFIG IN.safetensors OUT.safetensors
      IN holds every parameter under our names plus "input" and "dy" (dL/doutput);
      runs forward (train mode) and backward, writes "output", "grad.<param>" for every
      trainable parameter, and the updated running statistics.
  nncfg_torch.py inputs CONFIG W.safetensors OUT.safetensors [--batch B] [--seed S]
      copies W and adds "input" ~ N(0, 1) {B, c, h, w} and "dy" ~ N(0, 1) of the output's shape.
  nncfg_torch.py compare CONFIG OURS.safetensors TORCH.safetensors [--tol T]
      relative error per tensor, max|a - b| / max|b| (b: PyTorch), worst per group
      (output; grad/state by layer kind and local name); PASS when every tensor is <= T (1e-4).
  nncfg_torch.py bench CONFIG --batch B --threads T --steps S [--infer]
      prints "train_s=<seconds per step>" (forward, backward, Adam) or "infer_s=<seconds>" and
      "peak_rss_mb=<MB>".
"""
import json
import resource
import struct
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

DTYPES = {"F32": (torch.float32, 4), "F64": (torch.float64, 8), "I64": (torch.int64, 8),
          "I32": (torch.int32, 4), "U8": (torch.uint8, 1)}


def st_read(path):
    """The published layout: u64 little-endian header length, JSON header, data."""
    with open(path, "rb") as f:
        blob = f.read()
    (n,) = struct.unpack("<Q", blob[:8])
    header = json.loads(blob[8:8 + n].decode("utf-8"))
    base = 8 + n
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        dtype, size = DTYPES[info["dtype"]]
        b, e = info["data_offsets"]
        count = 1
        for d in info["shape"]:
            count *= d
        assert e - b == count * size, name
        t = torch.frombuffer(bytearray(blob[base + b:base + e]), dtype=dtype) if count else \
            torch.zeros(0, dtype=dtype)
        out[name] = t.reshape(info["shape"]).clone()
    return out


def st_write(path, tensors):
    names = sorted(tensors)
    header, chunks, off = {}, [], 0
    for name in names:
        t = tensors[name].detach().contiguous()
        code = {torch.float32: "F32", torch.float64: "F64", torch.int64: "I64"}[t.dtype]
        raw = t.numpy().tobytes()
        header[name] = {"dtype": code, "shape": list(t.shape), "data_offsets": [off, off + len(raw)]}
        chunks.append(raw)
        off += len(raw)
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for c in chunks:
            f.write(c)


def _int(opts, key, default):
    return int(opts[key]) if key in opts else default


def _pair(opts, key, kh, kw, default):
    v = _int(opts, key, default)
    return (_int(opts, kh, v), _int(opts, kw, v))


class CfgNet(nn.Module):
    """A DAG of torch modules read from our config. Values are keyed by layer name; module keys
    replace '.' (not allowed by torch) with '__', and param_name() maps them back."""

    def __init__(self, text):
        super().__init__()
        self.mods = nn.ModuleDict()
        self.steps = []  # (kind, name, inputs, opts)
        shapes = {}
        prev = "input"
        self.output = None
        index = 0
        for raw in text.splitlines():
            line = raw.split("#", 1)[0].split()
            if not line:
                continue
            kind, words = line[0], line[1:]
            opts, bare = {}, []
            for w in words:
                if "=" in w:
                    k, v = w.split("=", 1)
                    opts[k] = v
                else:
                    bare.append(w)
            if kind == "input":
                shapes["input"] = (int(opts["c"]), int(opts["h"]), int(opts["w"])) if "c" in opts \
                    else (int(opts["f"]),)
                continue
            if kind == "output":
                self.output = bare[0]
                continue
            name = opts.pop("name", "%s%d" % (kind, index))
            index += 1
            ins = opts.pop("in").split(",") if "in" in opts else (bare if bare else [prev])
            s = shapes[ins[0]]
            mod = None
            if kind == "conv":
                k = _pair(opts, "k", "kh", "kw", 3)
                st = _pair(opts, "s", "sh", "sw", 1)
                p = _pair(opts, "p", "ph", "pw", 0)
                d = _pair(opts, "d", "dh", "dw", 1)
                g = _int(opts, "g", 1)
                out = int(opts["out"])
                mod = nn.Conv2d(s[0], out, k, st, p, d, g, bias=bool(_int(opts, "bias", 1)))
                ho = (s[1] + 2 * p[0] - d[0] * (k[0] - 1) - 1) // st[0] + 1
                wo = (s[2] + 2 * p[1] - d[1] * (k[1] - 1) - 1) // st[1] + 1
                shape = (out, ho, wo)
            elif kind == "bn":
                eps, mom = float(opts.get("eps", 1e-5)), float(opts.get("momentum", 0.1))
                mod = (nn.BatchNorm2d if len(s) == 3 else nn.BatchNorm1d)(s[0], eps, mom)
                shape = s
            elif kind == "gn":
                mod = nn.GroupNorm(_int(opts, "groups", 32), s[0], float(opts.get("eps", 1e-5)))
                shape = s
            elif kind in ("relu", "leakyrelu", "elu", "add", "flatten"):
                shape = s if kind != "flatten" else (int(torch.tensor(s).prod()),)
            elif kind == "concat":
                shape = (sum(shapes[i][0] for i in ins),) + tuple(s[1:])
            elif kind in ("maxpool", "avgpool"):
                k = _pair(opts, "k", "kh", "kw", 2)
                st = (_int(opts, "sh", _int(opts, "s", k[0])), _int(opts, "sw", _int(opts, "s", k[1])))
                p = _pair(opts, "p", "ph", "pw", 0)
                if kind == "maxpool":
                    mod = nn.MaxPool2d(k, st, p)
                else:
                    mod = nn.AvgPool2d(k, st, p, count_include_pad=bool(_int(opts, "count_pad", 1)))
                shape = (s[0], (s[1] + 2 * p[0] - k[0]) // st[0] + 1, (s[2] + 2 * p[1] - k[1]) // st[1] + 1)
            elif kind == "gap":
                mod = nn.AdaptiveAvgPool2d(1)
                shape = (s[0], 1, 1)
            elif kind == "upsample":
                mode = opts.get("mode", "nearest")
                if "h" in opts:
                    size = (int(opts["h"]), int(opts["w"]))
                else:
                    sc = _int(opts, "scale", 2)
                    size = (s[1] * sc, s[2] * sc)
                mod = nn.Upsample(size=size, mode=mode,
                                  align_corners=False if mode == "bilinear" else None)
                shape = (s[0],) + size
            elif kind == "linear":
                fin = int(torch.tensor(s).prod())
                out = int(opts["out"])
                mod = nn.Linear(fin, out, bias=bool(_int(opts, "bias", 1)))
                shape = (out,)
            else:
                raise ValueError("unknown layer kind %s" % kind)
            if mod is not None:
                self.mods[name.replace(".", "__")] = mod
            self.steps.append((kind, name, ins, opts))
            shapes[name] = shape
            prev = name
        if self.output is None:
            self.output = prev

    @staticmethod
    def param_name(key):
        # "mods.layer1__0__conv1.weight" -> "layer1.0.conv1.weight"
        if key.startswith("mods."):
            key = key[len("mods."):]
        mod, _, local = key.rpartition(".")
        return mod.replace("__", ".") + "." + local

    def forward(self, x):
        vals = {"input": x}
        for kind, name, ins, opts in self.steps:
            a = vals[ins[0]]
            key = name.replace(".", "__")
            if kind == "relu":
                y = F.relu(a)
            elif kind == "leakyrelu":
                y = F.leaky_relu(a, float(opts.get("slope", 0.01)))
            elif kind == "elu":
                y = F.elu(a, float(opts.get("alpha", 1.0)))
            elif kind == "add":
                y = a
                for i in ins[1:]:
                    y = y + vals[i]
            elif kind == "concat":
                y = torch.cat([vals[i] for i in ins], 1)
            elif kind == "flatten":
                y = torch.flatten(a, 1)
            elif kind == "linear":
                y = self.mods[key](torch.flatten(a, 1))
            else:
                y = self.mods[key](a)
            vals[name] = y
        return vals[self.output]


def named_state(model):
    return {CfgNet.param_name(k): v for k, v in model.state_dict().items()}


def cmd_parity(cfg, inp, outp):
    torch.set_num_threads(1)
    model = CfgNet(open(cfg).read())
    data = st_read(inp)
    state = {}
    for k in model.state_dict():
        state[k] = data[CfgNet.param_name(k)]
    model.load_state_dict(state)
    model.train()
    x = data["input"]
    y = model(x)
    y.backward(data["dy"])
    out = {"output": y.detach()}
    for k, p in model.named_parameters():
        out["grad." + CfgNet.param_name(k)] = p.grad.detach()
    for k, v in model.state_dict().items():
        if "running" in k:
            out["state." + CfgNet.param_name(k)] = v.detach()
    st_write(outp, out)


def input_shape(text):
    first = [l.split() for l in text.splitlines() if l.split() and l.split()[0] == "input"][0]
    o = dict(w.split("=") for w in first[1:])
    return (int(o["c"]), int(o["h"]), int(o["w"])) if "c" in o else (int(o["f"]),)


def cmd_inputs(cfg, wpath, outp, batch, seed):
    text = open(cfg).read()
    model = CfgNet(text)
    data = st_read(wpath)
    g = torch.Generator().manual_seed(seed)
    x = torch.randn((batch,) + input_shape(text), generator=g)
    model.eval()
    with torch.no_grad():
        shape = model(x).shape
    data["input"] = x
    data["dy"] = torch.randn(shape, generator=g)
    st_write(outp, data)


def cmd_compare(cfg, ours, theirs, tol):
    model = CfgNet(open(cfg).read())
    kind_of = {name: kind for kind, name, _, _ in model.steps}
    a, b = st_read(ours), st_read(theirs)
    groups, worst, failed, missing = {}, 0.0, [], []
    for name in sorted(b):
        if name not in a:
            missing.append(name)
            continue
        x, y = a[name].double(), b[name].double()
        if x.shape != y.shape:
            missing.append(name + " (shape)")
            continue
        den = y.abs().max().item()
        err = (x - y).abs().max().item() / (den if den > 0 else 1.0)
        if name == "output":
            group = "output"
        else:
            prefix, _, rest = name.partition(".")
            layer, _, local = rest.rpartition(".")
            group = "%s %s.%s" % (prefix, kind_of.get(layer, "?"), local)
        g = groups.setdefault(group, [0.0, "", 0])
        g[2] += 1
        if err >= g[0]:
            g[0], g[1] = err, name
        worst = max(worst, err)
        if not err <= tol:
            failed.append(name)
    for group in sorted(groups):
        e, name, n = groups[group]
        print("  %-22s %4d tensors  max rel err %.3e  (%s)" % (group, n, e, name))
    ok = not failed and not missing
    print("%s worst=%.3e tol=%.0e tensors=%d%s%s" % (
        "PASS" if ok else "FAIL", worst, tol, sum(g[2] for g in groups.values()),
        " over: " + ",".join(failed[:5]) if failed else "",
        " missing: " + ",".join(missing[:5]) if missing else ""))
    return 0 if ok else 1


def cmd_bench(cfg, batch, threads, steps, infer):
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    text = open(cfg).read()
    model = CfgNet(text)
    x = torch.randn((batch,) + input_shape(text))
    if infer:
        model.eval()
        with torch.no_grad():
            for _ in range(3):
                model(x)
            t0 = time.perf_counter()
            for _ in range(steps):
                model(x)
            dt = (time.perf_counter() - t0) / steps
        print("infer_s=%.6f" % dt)
    else:
        model.train()
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        y0 = model(x)
        target = torch.zeros_like(y0)

        def step():
            opt.zero_grad()
            loss = F.mse_loss(model(x), target)
            loss.backward()
            opt.step()

        for _ in range(2):
            step()
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        dt = (time.perf_counter() - t0) / steps
        print("train_s=%.6f" % dt)
    print("peak_rss_mb=%.1f" % (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0))


def main(argv):
    if len(argv) >= 5 and argv[1] == "parity":
        cmd_parity(argv[2], argv[3], argv[4])
        return 0
    if len(argv) >= 5 and argv[1] == "inputs":
        args = argv[5:]
        get = lambda k, d: int(args[args.index(k) + 1]) if k in args else d
        cmd_inputs(argv[2], argv[3], argv[4], get("--batch", 2), get("--seed", 0))
        return 0
    if len(argv) >= 5 and argv[1] == "compare":
        args = argv[5:]
        tol = float(args[args.index("--tol") + 1]) if "--tol" in args else 1e-4
        return cmd_compare(argv[2], argv[3], argv[4], tol)
    if len(argv) >= 3 and argv[1] == "bench":
        args = argv[3:]
        get = lambda k, d: int(args[args.index(k) + 1]) if k in args else d
        cmd_bench(argv[2], get("--batch", 1), get("--threads", 2), get("--steps", 5),
                  "--infer" in args)
        return 0
    sys.stderr.write(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
