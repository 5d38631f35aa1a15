# Data flows one way: io -> bev / geo -> model -> search -> outputs; sim and train sit beside.
find_library(LZF_LIBRARY lzf REQUIRED)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(geo)
add_subdirectory(bev)
add_subdirectory(sim)
add_subdirectory(model)
add_subdirectory(search)
add_subdirectory(train)
