cmake_minimum_required(VERSION 3.18)
project(ecml VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# make test-sanitize: AddressSanitizer + UndefinedBehaviorSanitizer over everything ecml compiles.
option(ECML_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(ECML_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(EcmlWarnings)

find_package(Torch REQUIRED)
find_package(GDAL CONFIG REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
include(GoogleTest)

# LibTorch's flags (ABI) go only to the targets that use tensors.
add_library(ecml_torch INTERFACE)
target_link_libraries(ecml_torch INTERFACE ${TORCH_LIBRARIES})
target_compile_options(ecml_torch INTERFACE ${TORCH_CXX_FLAGS})
target_compile_options(ecml_torch INTERFACE -Wno-unused-parameter)

add_subdirectory(src/ecml)
add_subdirectory(apps/ecml)

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
