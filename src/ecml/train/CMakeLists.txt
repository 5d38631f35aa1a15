ecml_module(train DEPS ecml_core ecml_io ecml_geo ecml_bev ecml_model ecml_search ecml_localize ecml_torch yaml-cpp nlohmann_json::nlohmann_json)
# c10d's Gloo process group is declared only with USE_C10D_GLOO (Debian's libtorch is built with it).
set_source_files_properties(distributed.cpp PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO)
