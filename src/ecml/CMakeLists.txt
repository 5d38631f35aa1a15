# Data flows one way: io -> bev / geo -> model; search (pose grids, searches, posteriors) needs no
# LibTorch; localize is where models meet the search (energies of poses, ensembles, the cascade);
# sim and train sit beside; eval (the paper's experiment and its report, drawn by report) sits on top;
# protocol (places prepared by sim, folds evaluated by eval) above it.
find_library(LZF_LIBRARY lzf REQUIRED)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(geo)
add_subdirectory(bev)
add_subdirectory(sim)
add_subdirectory(model)
add_subdirectory(search)
add_subdirectory(localize)
add_subdirectory(track)
add_subdirectory(train)
add_subdirectory(report)
add_subdirectory(eval)
add_subdirectory(protocol)
