# Data flows one way: io -> bev / geo -> model -> search -> outputs; sim and train sit beside;
# eval (the paper's experiment and its report, drawn by report) sits on top.
find_library(LZF_LIBRARY lzf REQUIRED)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(geo)
add_subdirectory(bev)
add_subdirectory(sim)
add_subdirectory(model)
add_subdirectory(search)
add_subdirectory(train)
add_subdirectory(report)
add_subdirectory(eval)
