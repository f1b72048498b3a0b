// SPDX-License-Identifier: Apache-2.0
#include "core/util/atomic_file.h"

#include "core/util/error.h"

#include <cstdio>
#include <fstream>
#include <unistd.h>

namespace specden::core {

void write_file_atomically(const std::string& path, const std::string& bytes)
{
    const std::string tmp = path + ".tmp" + std::to_string(::getpid());
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out)
            SPECDEN_ERROR(path, ": cannot write (temporary file ", tmp, ")");
        out.write(bytes.data(), std::streamsize(bytes.size()));
        out.flush();
        if (!out) {
            std::remove(tmp.c_str());
            SPECDEN_ERROR(path, ": write failed");
        }
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        SPECDEN_ERROR(path, ": cannot rename temporary file into place");
    }
}

}  // namespace specden::core
