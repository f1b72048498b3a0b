// SPDX-License-Identifier: Apache-2.0
// Each engine op against the naive reference on random data and awkward shapes.
#include "core/engine/conv.h"
#include "core/engine/pool.h"
#include "core/engine/upsample.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <numeric>

using namespace specden;
using core::DataType;

namespace {

std::vector<DataType> precisions(const core::Engine& e)
{
    std::vector<DataType> p{DataType::F32};
    if (e.has_native_bf16())
        p.push_back(DataType::BF16);
    return p;
}

struct ConvCase {
    std::vector<int> segments;  // >1 segment: a zero-copy concatenation
    int out_channels, height, width;
    core::Activation act;
};

}  // namespace

TEST_CASE("conv: matches reference on odd sizes, padded channels and concatenations")
{
    core::Engine engine;
    const int block = engine.channel_block();
    const std::vector<ConvCase> cases = {
        {{3}, 5, 1, 1, core::Activation::None},
        {{10}, 32, 7, 13, core::Activation::ReLU},
        {{43}, 57, 17, 9, core::Activation::LeakyReLU},
        {{16}, 16, 16, 16, core::Activation::ReLU},
        {{43, 32}, 76, 11, 6, core::Activation::LeakyReLU},
        {{101, 10}, 3, 5, 23, core::Activation::None},
    };
    for (DataType dt : precisions(engine)) {
        for (size_t ci = 0; ci < cases.size(); ++ci) {
            const ConvCase& k = cases[ci];
            const int in = std::accumulate(k.segments.begin(), k.segments.end(), 0);
            CAPTURE(core::name_of(dt));
            CAPTURE(ci);
            uint32_t seed = uint32_t(100 + ci);
            reference::Chw src = test::random_chw(in, k.height, k.width, seed);
            std::vector<float> w = test::random_values(size_t(k.out_channels) * in * 9, seed + 1, -0.3f, 0.3f);
            std::vector<float> b = test::random_values(k.out_channels, seed + 2);
            if (dt == DataType::BF16) {  // the reference sees what bf16 storage keeps
                src.v = test::bf16_rounded(src.v);
                w = test::bf16_rounded(w);
            }
            core::ConvDesc d;
            d.name = "conv_case" + std::to_string(ci);
            d.src_segments = k.segments;
            int padded = 0;
            for (int s : k.segments) padded += core::round_up(s, block);
            d.src = {padded, k.height, k.width, dt, block};
            d.dst_channels = k.out_channels;
            d.activation = k.act;
            d.slope = 0.1f;
            d.weights_oihw = &w;
            d.bias = &b;
            core::Conv conv(d, engine);

            test::TensorBuffer sbuf(d.src), dbuf(conv.dst_desc());
            // Segments are packed at their padded offsets, as the planner places them.
            int logical = 0, offset = 0;
            for (int s : k.segments) {
                reference::Chw part(s, k.height, k.width);
                std::copy_n(src.v.begin() + long(logical) * k.height * k.width,
                            size_t(s) * k.height * k.width, part.v.begin());
                test::TensorBuffer tmp({core::round_up(s, block), k.height, k.width, dt, block});
                tmp.pack(part);
                for (int c = 0; c < tmp.desc.channels; ++c)
                    for (int y = 0; y < k.height; ++y)
                        for (int x = 0; x < k.width; ++x)
                            sbuf.set(offset + c, y, x, tmp.get(c, y, x));
                logical += s;
                offset += core::round_up(s, block);
            }
            std::vector<char> scratch(conv.scratch_byte_size() + 64);
            conv.bind({{d.src, sbuf.ptr()}}, {conv.dst_desc(), dbuf.ptr()}, scratch.data());
            conv.finalize(engine);
            conv.execute(engine);
            engine.stream().wait();

            reference::Chw want = reference::conv3x3(src, w, b, k.out_channels, k.act, 0.1f);
            reference::Chw got = dbuf.unpack(k.out_channels);
            // fp32: only summation order differs. bf16: the destination is stored in
            // bf16 (8-bit mantissa, relative error <= 2^-8), so nMSE stays below 1e-4.
            const double limit = dt == DataType::F32 ? 1e-10 : 1e-4;
            CHECK(reference::normalised_mse(got.v, want.v) < limit);
            // Padded output channels must stay exactly 0 so a later concat is safe.
            for (int c = k.out_channels; c < conv.dst_desc().channels; ++c)
                CHECK(dbuf.get(c, k.height / 2, k.width / 2) == 0.f);
        }
    }
}

TEST_CASE("pool and upsample: match reference exactly")
{
    core::Engine engine;
    const int block = engine.channel_block();
    const int shapes[][3] = {{3, 2, 2}, {32, 8, 14}, {57, 18, 6}, {101, 2, 30}};
    for (DataType dt : precisions(engine)) {
        for (const auto& s : shapes) {
            const int c = s[0], h = s[1], w = s[2];
            CAPTURE(core::name_of(dt));
            CAPTURE(c);
            CAPTURE(h);
            CAPTURE(w);
            reference::Chw src = test::random_chw(c, h, w, uint32_t(c * 7 + h));
            if (dt == DataType::BF16)
                src.v = test::bf16_rounded(src.v);
            core::TensorDesc sd{core::round_up(c, block), h, w, dt, block};
            test::TensorBuffer sbuf(sd);
            sbuf.pack(src);
            std::vector<char> scratch(1 << 16);

            core::Pool pool({"pool_case", sd}, engine);
            test::TensorBuffer pbuf(pool.dst_desc());
            pool.bind({{sd, sbuf.ptr()}}, {pool.dst_desc(), pbuf.ptr()}, scratch.data());
            pool.finalize(engine);
            pool.execute(engine);

            core::Upsample up({"upsample_case", sd}, engine);
            test::TensorBuffer ubuf(up.dst_desc());
            up.bind({{sd, sbuf.ptr()}}, {up.dst_desc(), ubuf.ptr()}, scratch.data());
            up.finalize(engine);
            up.execute(engine);
            engine.stream().wait();

            // Max and nearest copy values, so any precision must be exact.
            CHECK(reference::max_abs_diff(pbuf.unpack(c).v, reference::maxpool2x2(src).v) == 0.0);
            CHECK(reference::max_abs_diff(ubuf.unpack(c).v, reference::upsample2x(src).v) == 0.0);
        }
    }
}

TEST_CASE("pool: refuses an odd size, naming the layer")
{
    core::Engine engine;
    core::TensorDesc sd{16, 5, 4, DataType::F32, engine.channel_block()};
    sd.channels = engine.channel_block();
    CHECK_THROWS_WITH_AS(core::Pool({"pool3", sd}, engine), doctest::Contains("pool3"),
                         std::invalid_argument);
}
