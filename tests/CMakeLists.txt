# Shared test helpers (temporary folders, ../shared lookup).
add_library(ecml_testing INTERFACE)
target_include_directories(ecml_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

ecml_module_tests(core)
ecml_module_tests(io)
ecml_module_tests(geo)
ecml_module_tests(bev DEPS ecml_io)
ecml_module_tests(sim)
ecml_module_tests(model)
ecml_module_tests(search)
ecml_module_tests(train DEPS ecml_sim)
ecml_module_tests(apps)
