// SPDX-License-Identifier: Apache-2.0
// MPI_COMM_WORLD as the trainer's Collective (Open MPI from Debian), for
// `mpirun -np N specden-train ...`. Built only when CMake finds MPI.
#pragma once

#include "core/train/collective.h"

#include <memory>

namespace specden {

class MpiCollective : public core::train::Collective {
public:
    /// Initialises MPI when an MPI launcher started this process (mpirun sets
    /// OMPI_COMM_WORLD_SIZE or PMI/PMIx variables); nullptr for a plain run, which
    /// then trains alone exactly as a build without MPI does.
    static std::unique_ptr<MpiCollective> start_if_launched(int* argc, char*** argv);
    ~MpiCollective() override;  // MPI_Finalize

    int rank() const override { return m_rank; }
    int size() const override { return m_size; }
    void sum(float* values, size_t count) override;
    void sum(double* values, size_t count) override;

    /// Ends every process of the job with `status`: a rank that fails alone would
    /// leave the others waiting in the next sum.
    [[noreturn]] void abort_all(int status);

private:
    MpiCollective();
    int m_rank = 0, m_size = 1;
};

}  // namespace specden
