// SPDX-License-Identifier: Apache-2.0
#include "plugin/train/mpi_collective.h"

#include "core/util/error.h"

#include <mpi.h>

#include <climits>
#include <cstdlib>

namespace specden {

namespace {

bool launched_by_mpi()
{
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

template <class T>
void allreduce(T* values, size_t count, MPI_Datatype type)
{
    // MPI counts are int: sum in chunks so any gradient size works.
    while (count > 0) {
        const int n = int(std::min<size_t>(count, INT_MAX / 2));
        if (MPI_Allreduce(MPI_IN_PLACE, values, n, type, MPI_SUM, MPI_COMM_WORLD) != MPI_SUCCESS)
            SPECDEN_ERROR("MPI_Allreduce of ", n, " values failed");
        values += n;
        count -= size_t(n);
    }
}

}  // namespace

std::unique_ptr<MpiCollective> MpiCollective::start_if_launched(int* argc, char*** argv)
{
    if (!launched_by_mpi()) return nullptr;
    MPI_Init(argc, argv);
    return std::unique_ptr<MpiCollective>(new MpiCollective());
}

MpiCollective::MpiCollective()
{
    MPI_Comm_rank(MPI_COMM_WORLD, &m_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &m_size);
}

MpiCollective::~MpiCollective() { MPI_Finalize(); }

void MpiCollective::sum(float* values, size_t count) { allreduce(values, count, MPI_FLOAT); }
void MpiCollective::sum(double* values, size_t count) { allreduce(values, count, MPI_DOUBLE); }

void MpiCollective::abort_all(int status)
{
    MPI_Abort(MPI_COMM_WORLD, status);
    std::exit(status);
}

}  // namespace specden
