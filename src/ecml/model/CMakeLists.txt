ecml_module(model DEPS ecml_core ecml_bev ecml_torch ${OpenCV_LIBS} nlohmann_json::nlohmann_json)

# fast_softmax.cpp splits its rows with at::parallel_for, which this LibTorch runs through OpenMP
# pragmas in its headers: without -fopenmp they compile to one thread. The flag for that file alone
# (so it skips the target's precompiled LibTorch header), and the OpenMP runtime LibTorch uses.
find_package(OpenMP REQUIRED COMPONENTS CXX)
set_source_files_properties(fast_softmax.cpp PROPERTIES COMPILE_OPTIONS "${OpenMP_CXX_FLAGS}"
                                                        SKIP_PRECOMPILE_HEADERS ON)
target_link_libraries(ecml_model PRIVATE ${OpenMP_CXX_LIBRARIES})
