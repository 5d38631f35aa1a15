ecml_module(localize DEPS ecml_core ecml_io ecml_geo ecml_bev ecml_model ecml_search ecml_torch nlohmann_json::nlohmann_json)
# The shipped models are found beside the executable, where `make install` puts them, or in the
# source tree (shipped_models.h).
target_compile_definitions(ecml_localize PRIVATE ECML_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           ECML_INSTALLED_MODELS_DIR="${CMAKE_INSTALL_PREFIX}/share/ecml/models")
