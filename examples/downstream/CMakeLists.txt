# A project of its own that uses an installed mvrl:
#   cmake --install build --prefix PREFIX
#   cmake -S examples/downstream -B B -DCMAKE_PREFIX_PATH=PREFIX && cmake --build B && B/corridor_ppo OUT_DIR
cmake_minimum_required(VERSION 3.18)
project(mvrl_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

find_package(mvrl 0.1 REQUIRED)

add_executable(corridor_ppo corridor_ppo.cpp)
target_link_libraries(corridor_ppo PRIVATE mvrl::algorithms)
