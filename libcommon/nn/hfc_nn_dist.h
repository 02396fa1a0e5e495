/* Data-parallel training over MPI: every process holds the whole model, computes gradients on
 * its share of the global batch, and the gradients are summed across processes before each
 * optimiser step, so all processes apply the same update.
 *
 * The sum is deterministic and identical on every rank: gradients are gathered (MPI_Allgather,
 * in chunks of 1 Mi floats) and each rank adds them up itself in rank order 0, 1, ..., in
 * double, then rounds once to float. A reduction tree inside MPI_Allreduce could add in an
 * order that depends on the process count or the network, so it is not used for gradients.
 *
 * Built with MPI when CMake finds it (find_package(MPI COMPONENTS C)); otherwise every function
 * but hfc_nn_dist_available returns HFC_EUNSUPPORTED. Run with, e.g.,
 *   mpirun -np 2 ./train ...       (as root: OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1)
 * A program started without mpirun runs as a single process (MPI singleton). */
#ifndef HFC_NN_DIST_H
#define HFC_NN_DIST_H

#include <stddef.h>

#include "nn/hfc_nn_optim.h"

typedef struct hfc_nn_dist hfc_nn_dist;

/* 1 when this build has MPI. */
int hfc_nn_dist_available(void);

/* Initialises MPI (unless the program already did) on MPI_COMM_WORLD. argc/argv may be NULL.
 * *out is owned by the caller: hfc_nn_dist_finalize. */
int hfc_nn_dist_init(int *argc, char ***argv, hfc_nn_dist **out);
/* Finalises MPI if hfc_nn_dist_init initialised it, and frees d. NULL is a no-op. */
void hfc_nn_dist_finalize(hfc_nn_dist *d);
int hfc_nn_dist_rank(const hfc_nn_dist *d);
int hfc_nn_dist_size(const hfc_nn_dist *d);

/* Every params[i].g becomes scale * (sum over ranks of that rank's g), identically on all
 * ranks. With per-rank gradients of a mean over the rank's samples, scale = 1 / size gives the
 * global mean when the shares are equal; with sums divided by the global batch size, scale = 1.
 * All ranks must pass the same parameter list (sizes are checked: HFC_EMISMATCH). */
int hfc_nn_dist_allreduce_grads(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params,
                                double scale);
/* Copies rank 0's parameter values to every rank (start of training). */
int hfc_nn_dist_broadcast_params(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params);
/* vals[i] = sum over ranks in rank order (losses, counts); identical on all ranks. */
int hfc_nn_dist_sum(hfc_nn_dist *d, double *vals, size_t n);
int hfc_nn_dist_barrier(hfc_nn_dist *d);

#endif
