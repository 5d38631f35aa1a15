# libFuzzer targets for every reader of hostile input. A separate project built with
# clang, AddressSanitizer and UndefinedBehaviorSanitizer over the torch-free libraries (core, io, bev,
# geo, the model spec and the training-config parser); the torch payload of model and checkpoint files sits behind
# the checked container fuzzed here (magic, length, CRC-32), and a test flips each of its bytes.
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz -j2
#   scripts/fuzz.sh [SECONDS]      every target for SECONDS each, seeds from fuzz/seeds.sh
cmake_minimum_required(VERSION 3.18)
project(ecml_fuzz LANGUAGES CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)

set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
file(GLOB LIB_SOURCES ${ROOT}/src/ecml/core/*.cpp ${ROOT}/src/ecml/io/*.cpp ${ROOT}/src/ecml/geo/*.cpp
     ${ROOT}/src/ecml/bev/*.cpp)
add_library(ecml_fuzz_libs STATIC ${LIB_SOURCES} ${ROOT}/src/ecml/model/model_spec.cpp
            ${ROOT}/src/ecml/train/train_config.cpp)
target_include_directories(ecml_fuzz_libs PUBLIC ${ROOT}/src)
target_compile_options(ecml_fuzz_libs PUBLIC -g -O1 ${SANITIZE} -fsanitize=fuzzer-no-link)
target_link_options(ecml_fuzz_libs PUBLIC ${SANITIZE})
target_link_libraries(ecml_fuzz_libs PUBLIC ${OpenCV_LIBS} nlohmann_json::nlohmann_json GDAL::GDAL yaml-cpp
                      Threads::Threads ${LZF_LIBRARY})

foreach(target kitti_bin pcd npy las oxts kitti_drive manifest checked_file train_config map)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE ecml_fuzz_libs)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
