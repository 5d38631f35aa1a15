# The Python module ecml: importable from the build folder (PYTHONPATH=build/python), installed
# into Python's platform site-packages by `make install`.
pybind11_add_module(ecml_python ecml_python.cpp)
set_target_properties(ecml_python PROPERTIES OUTPUT_NAME ecml LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(ecml_python PRIVATE ecml_localize ecml_track ecml_io ecml_geo ecml_bev nlohmann_json::nlohmann_json)
ecml_strict_warnings(ecml_python)
configure_file(ecml.pyi ${PROJECT_BINARY_DIR}/python/ecml.pyi COPYONLY)

# Relative to the install prefix: /usr/local/lib/python3.X/dist-packages is on Debian's sys.path.
set(ECML_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "where make install puts the Python module (relative: under the install prefix)")
install(TARGETS ecml_python LIBRARY DESTINATION ${ECML_PYTHON_INSTALL_DIR})
install(FILES ecml.pyi DESTINATION ${ECML_PYTHON_INSTALL_DIR})
