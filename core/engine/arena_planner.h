// SPDX-License-Identifier: Apache-2.0
// Plans byte offsets of tensors in one arena from their lifetimes. Owns no memory.
#pragma once

#include <cstddef>
#include <vector>

namespace specden::core {

class ArenaPlanner {
public:
    explicit ArenaPlanner(size_t alignment = 64) : m_alignment(alignment) {}

    /// A block live from op `first_op` to op `last_op` inclusive. Returns its id.
    int add(size_t byte_size, int first_op, int last_op);

    /// Places every block: largest first, each at the best-fitting gap among the
    /// blocks whose lifetimes overlap its own. Returns the arena size.
    size_t plan();

    size_t byte_offset(int id) const { return m_blocks.at(id).byte_offset; }
    size_t byte_size(int id) const { return m_blocks.at(id).byte_size; }
    int first_op(int id) const { return m_blocks.at(id).first_op; }
    int last_op(int id) const { return m_blocks.at(id).last_op; }
    size_t total_byte_size() const { return m_total; }
    size_t alignment() const { return m_alignment; }
    size_t count() const { return m_blocks.size(); }

private:
    struct Block {
        size_t byte_size;
        int first_op, last_op;
        size_t byte_offset = 0;
    };
    size_t m_alignment;
    std::vector<Block> m_blocks;
    size_t m_total = 0;
};

}  // namespace specden::core
