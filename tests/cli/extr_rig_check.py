# Errors of an hfc-calib extrinsics output against hfc-synth's GT rig, after a rigid
# least-squares alignment (rotation + translation, no scale; Kabsch over the camera centres),
# and, for reference, in the world of board frame FRAME. Fails past the given limits.
# usage: extr_rig_check.py GT_BOARD_DIR OUT FRAME REFINE MAX_DEG MAX_CENTRE_M MAX_FOCAL
import json, math, os, sys
gt_dir, out, frame, refine = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"
max_deg, max_c, max_f = float(sys.argv[5]), float(sys.argv[6]), float(sys.argv[7])
def qmat(q):
    w, x, y, z = q; n = math.sqrt(w*w + x*x + y*y + z*z); w, x, y, z = w/n, x/n, y/n, z/n
    return [[1-2*(y*y+z*z), 2*(x*y-w*z), 2*(x*z+w*y)], [2*(x*y+w*z), 1-2*(x*x+z*z), 2*(y*z-w*x)], [2*(x*z-w*y), 2*(y*z+w*x), 1-2*(x*x+y*y)]]
def mm(A, B): return [[sum(A[i][k]*B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
def mv(A, v): return [sum(A[i][k]*v[k] for k in range(3)) for i in range(3)]
def T(A): return [[A[j][i] for j in range(3)] for i in range(3)]
def ang(A, B):
    M = mm(T(A), B); return math.degrees(math.acos(max(-1, min(1, (M[0][0] + M[1][1] + M[2][2] - 1) / 2))))
def read(d):
    cams = {}
    for l in open(os.path.join(d, "cameras.txt")):
        if l.startswith("#") or not l.strip(): continue
        f = l.split(); p = [float(x) for x in f[4:]]
        cams[f[0]] = [p[0]] + p if f[1] == "SIMPLE_PINHOLE" else p
    poses = {}
    lines = [l for l in open(os.path.join(d, "images.txt")) if not l.startswith("#")]
    for i in range(0, len(lines), 2):
        f = lines[i].split()
        if len(f) < 10: continue
        poses[f[9].split("/")[0]] = (qmat([float(x) for x in f[1:5]]), [float(x) for x in f[5:8]], cams[f[8]])
    return poses
def centre(R, t): return [-x for x in mv(T(R), t)]
def jacobi_eig(S):  # symmetric 4x4: eigenvector of the largest eigenvalue
    n = 4; A = [r[:] for r in S]; V = [[float(i == j) for j in range(n)] for i in range(n)]
    for _ in range(100):
        for p in range(n):
            for q in range(p + 1, n):
                if abs(A[p][q]) < 1e-15: continue
                th = 0.5 * math.atan2(2 * A[p][q], A[q][q] - A[p][p]); c, s = math.cos(th), math.sin(th)
                for k in range(n):
                    akp, akq = A[k][p], A[k][q]; A[k][p], A[k][q] = c*akp - s*akq, s*akp + c*akq
                for k in range(n):
                    apk, aqk = A[p][k], A[q][k]; A[p][k], A[q][k] = c*apk - s*aqk, s*apk + c*aqk
                for k in range(n):
                    vkp, vkq = V[k][p], V[k][q]; V[k][p], V[k][q] = c*vkp - s*vkq, s*vkp + c*vkq
    i = max(range(n), key=lambda i: A[i][i]); return [V[k][i] for k in range(n)]
gt, est = read(os.path.join(gt_dir, "calib")), read(out)
names = sorted(gt)
Pg = [centre(gt[n][0], gt[n][1]) for n in names]; Pe = [centre(est[n][0], est[n][1]) for n in names]
mg = [sum(p[k] for p in Pg) / len(Pg) for k in range(3)]; me = [sum(p[k] for p in Pe) / len(Pe) for k in range(3)]
H = [[sum((pe[i] - me[i]) * (pg[j] - mg[j]) for pe, pg in zip(Pe, Pg)) for j in range(3)] for i in range(3)]
(Sxx, Sxy, Sxz), (Syx, Syy, Syz), (Szx, Szy, Szz) = H  # Horn's quaternion method
N = [[Sxx+Syy+Szz, Syz-Szy, Szx-Sxz, Sxy-Syx], [Syz-Szy, Sxx-Syy-Szz, Sxy+Syx, Szx+Sxz],
     [Szx-Sxz, Sxy+Syx, -Sxx+Syy-Szz, Syz+Szy], [Sxy-Syx, Szx+Sxz, Syz+Szy, -Sxx-Syy+Szz]]
A = qmat(jacobi_eig(N)); b = [mg[k] - mv(A, me)[k] for k in range(3)]  # X_gt = A X_est + b
wa = [0, 0, 0]
for n, pe, pg in zip(names, Pe, Pg):
    Rg, tg, Kg = gt[n]; Re, te, Ke = est[n]
    pa = [x + y for x, y in zip(mv(A, pe), b)]
    df = max(abs(Ke[0] / Kg[0] - 1), abs(Ke[1] / Kg[1] - 1))
    wa = [max(wa[0], ang(Rg, mm(Re, T(A)))), max(wa[1], math.dist(pa, pg)), max(wa[2], df)]
board = json.load(open(os.path.join(gt_dir, "gt", "board.json")))
fr = [x for x in board["frames"] if x["frame"] == frame][0]
RF = [fr["R"][0:3], fr["R"][3:6], fr["R"][6:9]]; tF = fr["t"]
wb = [0, 0]
for n in names:
    Rg, tg, Kg = gt[n]; Re, te, Ke = est[n]
    R = mm(Rg, RF); t = [a + c for a, c in zip(mv(Rg, tF), tg)]
    wb = [max(wb[0], ang(R, Re)), max(wb[1], math.dist(centre(R, t), centre(Re, te)))]
print("rigid-aligned: worst rotation %.4f deg, centre %.3f mm, focal %.4f%%; in board frame %d: "
      "rotation %.4f deg, centre %.3f mm" % (wa[0], wa[1] * 1e3, wa[2] * 100, frame, wb[0], wb[1] * 1e3))
ok = wa[0] < max_deg and wa[1] < max_c and (not refine or wa[2] < max_f)
sys.exit(0 if ok else 1)
