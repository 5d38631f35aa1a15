# ecml_strict_warnings(<target>): the warning set every ecml target compiles with.
function(ecml_strict_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Wunused -Woverloaded-virtual
    -Wformat=2 -Wimplicit-fallthrough)
endfunction()

# ecml_library(<name> SOURCES ... DEPS ...): one folder = one library target.
function(ecml_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  ecml_strict_warnings(${name})
endfunction()

# ecml_test(<name> SOURCES ... DEPS ...): a GoogleTest executable registered with CTest.
function(ecml_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ECML_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ECML_BINARY_DIR="${PROJECT_BINARY_DIR}")
  ecml_strict_warnings(${name})
  # A sanitizer build runs several times slower (tests/testing.h, kSanitizerSlowdown): a longer ceiling.
  if(ECML_SANITIZE)
    set(timeout 5400)
  else()
    set(timeout 900)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${timeout})
endfunction()

# ecml_module(<name> DEPS ...): the library of one folder under src/ecml (all its .cpp files).
# A folder with only headers becomes an INTERFACE library.
function(ecml_module name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(sources)
    ecml_library(ecml_${name} SOURCES ${sources} DEPS ${ARG_DEPS})
    if("ecml_torch" IN_LIST ARG_DEPS)
      # LibTorch headers cost 15-20 s per file; precompile them once per target.
      target_precompile_headers(ecml_${name} PRIVATE <torch/torch.h>)
    endif()
  else()
    add_library(ecml_${name} INTERFACE)
    target_include_directories(ecml_${name} INTERFACE ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(ecml_${name} INTERFACE ${ARG_DEPS})
  endif()
endfunction()

# ecml_module_tests(<name> DEPS ...): tests/<name>/*_test.cpp as one GoogleTest executable.
function(ecml_module_tests name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*_test.cpp)
  if(sources)
    ecml_test(ecml_${name}_tests SOURCES ${sources} DEPS ecml_${name} ecml_testing ${ARG_DEPS})
    if(TARGET ecml_${name} AND "${name}" MATCHES "^(model|localize|train|eval)$")
      target_precompile_headers(ecml_${name}_tests PRIVATE <torch/torch.h>)
    endif()
  endif()
endfunction()
