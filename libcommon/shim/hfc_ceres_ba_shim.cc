// Board bundle adjustment in Ceres (see hfc_ceres_ba_shim.h). The residual is written once, as a
// template, and differentiated by Ceres's automatic differentiation: no hand-written Jacobian
// can drift from the projection it differentiates. Every entry point catches all exceptions.
#include "shim/hfc_ceres_ba_shim.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <exception>
#include <vector>

extern "C" {
#include "core/hfc_error.h"
}

namespace {

constexpr int kIntr = 9;

// The projection of geom/hfc_camera.h (hfc_camera_project_world), templated.
struct BoardResidual {
  double X[3];
  double uv[2];

  template <typename T>
  bool operator()(const T *cam, const T *intr, const T *board, T *r) const {
    const T Xb[3] = {T(X[0]), T(X[1]), T(X[2])};
    T Xw[3], Xc[3];
    ceres::AngleAxisRotatePoint(board, Xb, Xw);
    for (int i = 0; i < 3; i++) Xw[i] += board[3 + i];
    ceres::AngleAxisRotatePoint(cam, Xw, Xc);
    for (int i = 0; i < 3; i++) Xc[i] += cam[3 + i];
    const T x = Xc[0] / Xc[2], y = Xc[1] / Xc[2];
    const T &k1 = intr[4], &k2 = intr[5], &p1 = intr[6], &p2 = intr[7], &k3 = intr[8];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
    const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
    r[0] = intr[0] * xd + intr[2] - T(uv[0]);
    r[1] = intr[1] * yd + intr[3] - T(uv[1]);
    return true;
  }
};

int solve(size_t n_cameras, double *cam_pose, double *cam_intr, size_t n_boards, double *board_pose,
          size_t n_obs, const hfc_ceres_ba_obs *obs, const hfc_ceres_ba_opts &o, double *residuals,
          hfc_ceres_ba_summary *summary) {
  ceres::Problem problem;
  ceres::LossFunction *loss = nullptr;
  if (o.loss == HFC_CERES_BA_LOSS_HUBER)
    loss = new ceres::HuberLoss(o.loss_scale);
  else if (o.loss == HFC_CERES_BA_LOSS_CAUCHY)
    loss = new ceres::CauchyLoss(o.loss_scale);
  // The problem owns the loss once a block uses it; without any block we must free it.
  std::vector<ceres::ResidualBlockId> blocks;
  blocks.reserve(n_obs);
  for (size_t i = 0; i < n_obs; i++) {
    auto *f = new ceres::AutoDiffCostFunction<BoardResidual, 2, 6, kIntr, 6>(
        new BoardResidual{{obs[i].X[0], obs[i].X[1], obs[i].X[2]}, {obs[i].uv[0], obs[i].uv[1]}});
    blocks.push_back(problem.AddResidualBlock(f, loss, cam_pose + 6 * obs[i].camera,
                                              cam_intr + kIntr * obs[i].camera,
                                              board_pose + 6 * obs[i].board));
  }
  if (n_obs == 0) delete loss;

  std::vector<int> fixed_intr;
  for (int i = 0; i < kIntr; i++)
    if (!(o.intr_mask & (1u << i))) fixed_intr.push_back(i);
  for (size_t c = 0; c < n_cameras; c++) {
    double *intr = cam_intr + kIntr * c;
    double *pose = cam_pose + 6 * c;
    if (!problem.HasParameterBlock(pose)) continue;  // a camera without observations
    if ((int)c == o.fixed_camera) problem.SetParameterBlockConstant(pose);
    if ((int)fixed_intr.size() == kIntr)
      problem.SetParameterBlockConstant(intr);
    else if (!fixed_intr.empty())
      problem.SetManifold(intr, new ceres::SubsetManifold(kIntr, fixed_intr));
  }
  (void)n_boards;

  ceres::Solver::Options so;
  so.linear_solver_type = n_cameras <= 64 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = o.threads;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  ceres::Solver::Summary sum;
  if (n_obs > 0) {
    ceres::Solve(so, &problem, &sum);
    if (sum.termination_type == ceres::FAILURE || sum.termination_type == ceres::USER_FAILURE)
      return hfc_error_set(HFC_ERANGE, "bundle adjustment failed: %s", sum.message.c_str());
  }

  double ss = 0;
  for (size_t i = 0; i < n_obs; i++) {
    double r[2];
    BoardResidual res{{obs[i].X[0], obs[i].X[1], obs[i].X[2]}, {obs[i].uv[0], obs[i].uv[1]}};
    res(cam_pose + 6 * obs[i].camera, cam_intr + kIntr * obs[i].camera,
        board_pose + 6 * obs[i].board, r);
    ss += r[0] * r[0] + r[1] * r[1];
    if (residuals) {
      residuals[2 * i] = r[0];
      residuals[2 * i + 1] = r[1];
    }
  }
  if (summary) {
    summary->initial_cost = n_obs ? sum.initial_cost : 0;
    summary->final_cost = n_obs ? sum.final_cost : 0;
    summary->rms = n_obs ? std::sqrt(ss / (double)n_obs) : 0;
    summary->iterations = n_obs ? (int)sum.iterations.size() - 1 : 0;
    summary->converged = n_obs ? sum.termination_type == ceres::CONVERGENCE : 1;
  }
  return 0;
}

}  // namespace

extern "C" hfc_ceres_ba_opts hfc_ceres_ba_opts_default(void) {
  hfc_ceres_ba_opts o;
  o.loss = HFC_CERES_BA_LOSS_HUBER;
  o.loss_scale = 1.0;
  o.intr_mask = 0;
  o.fixed_camera = 0;
  o.max_iterations = 100;
  o.threads = 1;
  return o;
}

extern "C" int hfc_ceres_ba_solve(size_t n_cameras, double *cam_pose, double *cam_intr,
                                  size_t n_boards, double *board_pose, size_t n_obs,
                                  const hfc_ceres_ba_obs *obs, const hfc_ceres_ba_opts *opts,
                                  double *residuals, hfc_ceres_ba_summary *summary) {
  hfc_ceres_ba_opts o = opts ? *opts : hfc_ceres_ba_opts_default();
  if (o.loss < HFC_CERES_BA_LOSS_NONE || o.loss > HFC_CERES_BA_LOSS_CAUCHY)
    return hfc_error_set(HFC_EINVAL, "bundle adjustment: unknown loss %d", o.loss);
  if (o.loss != HFC_CERES_BA_LOSS_NONE && !(o.loss_scale > 0 && std::isfinite(o.loss_scale)))
    return hfc_error_set(HFC_EINVAL, "bundle adjustment: loss scale %g is not > 0", o.loss_scale);
  if (o.max_iterations < 1 || o.threads < 1 || o.intr_mask >= (1u << kIntr))
    return hfc_error_set(HFC_EINVAL, "bundle adjustment: bad options");
  if (o.fixed_camera >= (int)n_cameras)
    return hfc_error_set(HFC_EINVAL, "bundle adjustment: fixed camera %d of %zu", o.fixed_camera,
                         n_cameras);
  if (n_obs && (!cam_pose || !cam_intr || !board_pose || !obs))
    return hfc_error_set(HFC_EINVAL, "bundle adjustment: NULL array");
  for (size_t i = 0; i < n_obs; i++) {
    if (obs[i].camera < 0 || (size_t)obs[i].camera >= n_cameras || obs[i].board < 0 ||
        (size_t)obs[i].board >= n_boards)
      return hfc_error_set(HFC_EINVAL,
                           "bundle adjustment: observation %zu: camera %d / board %d out of range",
                           i, obs[i].camera, obs[i].board);
    for (int k = 0; k < 3; k++)
      if (!std::isfinite(obs[i].X[k]) || (k < 2 && !std::isfinite(obs[i].uv[k])))
        return hfc_error_set(HFC_ERANGE, "bundle adjustment: observation %zu is not finite", i);
  }
  try {
    return solve(n_cameras, cam_pose, cam_intr, n_boards, board_pose, n_obs, obs, o, residuals,
                 summary);
  } catch (const std::exception &e) {
    return hfc_error_set(HFC_EINTERNAL, "bundle adjustment: %s", e.what());
  } catch (...) {
    return hfc_error_set(HFC_EINTERNAL, "bundle adjustment: unknown exception");
  }
}
