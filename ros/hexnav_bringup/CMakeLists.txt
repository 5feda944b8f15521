cmake_minimum_required(VERSION 3.8)
project(hexnav_bringup)

find_package(ament_cmake REQUIRED)

install(DIRECTORY launch
  DESTINATION share/${PROJECT_NAME}
)

# config/hexnav.yaml is a relative symlink to the repository's
# params/hexnav.yaml; install(DIRECTORY) would copy the link itself, which
# dangles once installed, so the file it points to is installed instead.
install(DIRECTORY config
  DESTINATION share/${PROJECT_NAME}
  PATTERN "hexnav.yaml" EXCLUDE
)
get_filename_component(HEXNAV_PARAMS "${CMAKE_CURRENT_SOURCE_DIR}/config/hexnav.yaml" REALPATH)
install(FILES "${HEXNAV_PARAMS}"
  DESTINATION share/${PROJECT_NAME}/config
  RENAME hexnav.yaml
)

ament_package()
