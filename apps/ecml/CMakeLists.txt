# The ecml CLI: main.cpp plus one small file per subcommand (each registers itself).
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(ecml ${command_sources})
target_link_libraries(ecml PRIVATE ecml_io ecml_geo ecml_bev ecml_sim ecml_model ecml_search ecml_localize ecml_track ecml_train ecml_eval ecml_protocol ecml_report
                      CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
ecml_strict_warnings(ecml)
set_target_properties(ecml PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# localize finds the shipped model in the source tree too (models/ecml-ct.ecml).
target_compile_definitions(ecml PRIVATE ECML_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# make install: the CLI and the shipped models (found there by shipped_models.h).
install(TARGETS ecml RUNTIME DESTINATION bin)
install(FILES ${PROJECT_SOURCE_DIR}/models/siamese.ecml ${PROJECT_SOURCE_DIR}/models/siamese-context96-v2.ecml
              ${PROJECT_SOURCE_DIR}/models/ecml-ct.ecml
        DESTINATION share/ecml/models)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/siamese-ensemble ${PROJECT_SOURCE_DIR}/models/baselines
        DESTINATION share/ecml/models FILES_MATCHING PATTERN "*.ecml")
