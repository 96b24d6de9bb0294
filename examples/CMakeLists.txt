add_executable(sdv_online_sac sdv_online_sac.cpp)
target_link_libraries(sdv_online_sac PRIVATE sdv_project_options)

# Needs HDF5 (the sdv_hdf5 target exists only when it was found).
if(TARGET sdv_hdf5)
  add_executable(sdv_dataset_info sdv_dataset_info.cpp)
  target_link_libraries(sdv_dataset_info PRIVATE sdv_project_options)
endif()
