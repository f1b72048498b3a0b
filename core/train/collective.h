// SPDX-License-Identifier: Apache-2.0
// The processes of a data-parallel training run, as the trainer needs them: who
// this one is, how many there are, and a sum over all of them. The core sees no
// MPI; plugin/train/mpi_collective implements this with MPI_Allreduce.
#pragma once

#include <cstddef>

namespace specden::core::train {

class Collective {
public:
    virtual ~Collective() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    /// Replaces `values` on every process by their sum over all processes.
    virtual void sum(float* values, size_t count) = 0;
    virtual void sum(double* values, size_t count) = 0;
};

}  // namespace specden::core::train
