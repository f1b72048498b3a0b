# SPDX-License-Identifier: Apache-2.0
# A downstream project: builds against an installed specden with find_package.
cmake_minimum_required(VERSION 3.25)
project(specden_example LANGUAGES CXX)
find_package(specden 0.1 CONFIG REQUIRED)
add_executable(example_denoise main.cpp)
target_link_libraries(example_denoise PRIVATE specden::specden)
