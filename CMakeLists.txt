cmake_minimum_required(VERSION 3.16)
project(scanner CXX C)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)

find_package(catkin REQUIRED COMPONENTS
  roscpp nodelet pluginlib std_msgs sensor_msgs rosgraph_msgs image_transport cv_bridge
  message_generation dynamic_reconfigure tf2 tf2_ros tf2_eigen geometry_msgs rosbag std_srvs
  diagnostic_updater nav_msgs)
find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(yaml-cpp REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
# PCL only where it is used (the outlier filter, the comparison, the scans' registration),
# privately: its headers cost minutes to compile.
find_package(PCL REQUIRED COMPONENTS common filters kdtree search io features registration
  sample_consensus)

add_message_files(FILES
  TriggerEvent.msg
  LaserState.msg
  FrameTruth.msg
  LaserLine.msg
  ScanProgress.msg
  ScanEnd.msg
  JointCommand.msg
  LaserSettings.msg)
add_service_files(FILES SaveCloud.srv SetLaserPower.srv)
generate_messages(DEPENDENCIES std_msgs)
# Run-time tunables; the .cfg is its own generator (#!/usr/bin/env python3, executable).
generate_dynamic_reconfigure_options(cfg/LineExtractor.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES scanner_core scanner_sim scanner_devices scanner_firmware
  CATKIN_DEPENDS roscpp nodelet std_msgs sensor_msgs message_runtime dynamic_reconfigure tf2_ros
  DEPENDS OpenCV)

# --- The microcontroller's logic (firmware/): plain C++11, no ROS, no heap ------------------------
# The same sources build for the board (firmware/board_teensy); here for the emulator, the
# simulator and the tests. Host code includes "firmware.h" / "protocol.h".
add_library(scanner_firmware STATIC firmware/src/protocol.cpp firmware/src/firmware.cpp)
set_target_properties(scanner_firmware PROPERTIES CXX_STANDARD 11 POSITION_INDEPENDENT_CODE ON)
target_include_directories(scanner_firmware PUBLIC firmware/src)

# --- ROS-free core: geometry, camera and port models, calibration file ---------------------------
file(GLOB SCANNER_CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
# The version and commit a scan records (core/build_info.h), made anew at every build.
set(SCANNER_BUILD_INFO "${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp")
add_custom_target(scanner_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${scanner_VERSION}
          -DOUTPUT=${SCANNER_BUILD_INFO} -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${SCANNER_BUILD_INFO}
  COMMENT "scanner: build info")
add_library(scanner_core ${SCANNER_CORE_SOURCES} ${SCANNER_BUILD_INFO})
add_dependencies(scanner_core scanner_build_info)
target_include_directories(scanner_core PUBLIC include ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(scanner_core PUBLIC ${OpenCV_LIBS} yaml-cpp
  PRIVATE ${PCL_LIBRARIES} Ceres::ceres PkgConfig::APRILTAG lz4 bz2)
target_include_directories(scanner_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(scanner_core PRIVATE ${PCL_DEFINITIONS})
# Nothing reads errno after maths; without it sqrt inlines in the per-pixel loops.
target_compile_options(scanner_core PRIVATE -fno-math-errno)

# --- ROS-free simulator: scene, renderer, water and sensor models --------------------------------
file(GLOB SCANNER_SIM_SOURCES CONFIGURE_DEPENDS src/sim/*.cpp)
add_library(scanner_sim ${SCANNER_SIM_SOURCES})
target_include_directories(scanner_sim PRIVATE ${EMBREE_INCLUDE_DIRS})
# libapriltag draws the tags of simulated targets.
target_link_libraries(scanner_sim PUBLIC scanner_core scanner_firmware PRIVATE ${EMBREE_LIBRARIES} PkgConfig::APRILTAG)
target_compile_options(scanner_sim PRIVATE -fno-math-errno)  # and the sensor loops vectorise

# --- ROS-free device layer: serial ports, the microcontroller's links, the emulated device -------
file(GLOB SCANNER_DEVICES_SOURCES CONFIGURE_DEPENDS src/devices/*.cpp)
add_library(scanner_devices ${SCANNER_DEVICES_SOURCES})
find_package(Threads REQUIRED)
target_link_libraries(scanner_devices PUBLIC scanner_core scanner_firmware Threads::Threads)

# --- ROS layer: conversions, parameters, node and nodelet classes ---------------------------------
file(GLOB SCANNER_ROS_SOURCES CONFIGURE_DEPENDS src/ros/*.cpp)
add_library(scanner_ros ${SCANNER_ROS_SOURCES})
target_include_directories(scanner_ros PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(scanner_ros PUBLIC scanner_sim scanner_devices scanner_core ${catkin_LIBRARIES})
add_dependencies(scanner_ros ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
add_dependencies(scanner_ros ${PROJECT_NAME}_gencfg)

# One thin main per node.
foreach(node scanner_sim_node line_extractor_node triangulator_node accumulator_node
    calibration_collector_node trigger_sync laser_controller joint_driver scan_recorder)
  add_executable(${node} src/nodes/${node}.cpp)
  target_link_libraries(${node} scanner_ros)
endforeach()
set_target_properties(scanner_sim_node PROPERTIES OUTPUT_NAME scanner_sim)
set_target_properties(line_extractor_node PROPERTIES OUTPUT_NAME line_extractor)
set_target_properties(triangulator_node PROPERTIES OUTPUT_NAME triangulator)
set_target_properties(accumulator_node PROPERTIES OUTPUT_NAME accumulator)
set_target_properties(calibration_collector_node PROPERTIES OUTPUT_NAME calibration_collector)

# Tools that read or write bags: the ROS layer's conversions, no master.
foreach(tool reconstruct_bag images_to_bag optimize_trajectory)
  add_executable(${tool} tools/${tool}.cpp)
  target_link_libraries(${tool} scanner_ros)
endforeach()
target_compile_definitions(optimize_trajectory PRIVATE SCANNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# ROS-free command-line tools.
foreach(tool render_frame sim_benchmark bench_extraction bench_line_accuracy extract_lines
    in_water_pinhole bench_pipeline bench_growth reconstruct_turntable
    scan_eval compare_to_reference register_scans scene_mesh calibrate_camera calibrate_port calibrate_lasers
    calibrate_axis calibration_merge render_calibration_views convert_cloud)
  add_executable(${tool} tools/${tool}.cpp)
  target_link_libraries(${tool} scanner_sim)
  target_compile_definitions(${tool} PRIVATE SCANNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# The microcontroller on pseudo-terminals: the device layer only.
add_executable(firmware_emulator tools/firmware_emulator.cpp)
target_link_libraries(firmware_emulator scanner_devices)

install(TARGETS scanner_core scanner_sim scanner_devices scanner_ros scanner_sim_node
  line_extractor_node triangulator_node accumulator_node scan_recorder reconstruct_bag images_to_bag
  calibration_collector_node trigger_sync laser_controller joint_driver
  render_frame sim_benchmark render_calibration_views
  bench_extraction extract_lines scan_eval compare_to_reference register_scans scene_mesh convert_cloud
  optimize_trajectory
  calibrate_camera calibrate_port calibrate_lasers calibrate_axis calibration_merge
  reconstruct_turntable firmware_emulator
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/scanner/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# --- Tests -----------------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  # The real third-party data sets live beside the repository, never inside it.
  # From the repository's real path: the workspace reaches it through a symlink (src/scanner).
  get_filename_component(SCANNER_REPO_REALPATH "${PROJECT_SOURCE_DIR}" REALPATH)
  get_filename_component(SCANNER_SHARED_DATA "${SCANNER_REPO_REALPATH}/../shared/data" ABSOLUTE)
  # A git worktree elsewhere finds it beside the main checkout.
  if(NOT IS_DIRECTORY "${SCANNER_SHARED_DATA}")
    execute_process(COMMAND git -C "${SCANNER_REPO_REALPATH}" rev-parse --path-format=absolute
                      --git-common-dir
                    OUTPUT_VARIABLE SCANNER_GIT_COMMON_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
                    ERROR_QUIET)
    if(SCANNER_GIT_COMMON_DIR)
      get_filename_component(SCANNER_MAIN_CHECKOUT "${SCANNER_GIT_COMMON_DIR}" DIRECTORY)
      get_filename_component(SCANNER_SHARED_DATA "${SCANNER_MAIN_CHECKOUT}/../shared/data" ABSOLUTE)
    endif()
  endif()
  set(SCANNER_TEST_DEFS
    SCANNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SCANNER_SHARED_DATA="${SCANNER_SHARED_DATA}")

  # Core tests link the core library only.
  file(GLOB CORE_TESTS CONFIGURE_DEPENDS test/core/*.cpp)
  catkin_add_gtest(test_core ${CORE_TESTS})
  # Ceres for the residual tests on fixed numbers; libapriltag too: the detection tests draw their
  # tags from its family tables, and decode libapriltag's test photos with its own JPEG decoder
  # (in apriltag-utils).
  target_link_libraries(test_core scanner_core Ceres::ceres PkgConfig::APRILTAG apriltag-utils
    gtest_main)
  target_compile_definitions(test_core PRIVATE ${SCANNER_TEST_DEFS})
  # The residuals' tests read the core's internal header.
  target_include_directories(test_core PRIVATE src/core)
  # The extract_lines, compare_to_reference, register_scans, scene_mesh and convert_cloud tools are tested end to end by
  # running them; test_core still links the core only.
  add_dependencies(test_core extract_lines compare_to_reference register_scans scene_mesh
    convert_cloud)
  target_compile_definitions(test_core PRIVATE
    SCANNER_EXTRACT_LINES="$<TARGET_FILE:extract_lines>"
    SCANNER_COMPARE_TO_REFERENCE="$<TARGET_FILE:compare_to_reference>"
    SCANNER_REGISTER_SCANS="$<TARGET_FILE:register_scans>"
    SCANNER_SCENE_MESH="$<TARGET_FILE:scene_mesh>"
    SCANNER_CONVERT_CLOUD="$<TARGET_FILE:convert_cloud>")

  # The firmware's logic against a fake board; links the firmware library only.
  catkin_add_gtest(test_firmware firmware/test/test_firmware.cpp)
  target_link_libraries(test_firmware scanner_firmware gtest_main)

  # PCL reads what we write; PCL's io only here.
  catkin_add_gtest(test_pcd_with_pcl test/pcl/test_pcd_with_pcl.cpp)
  target_link_libraries(test_pcd_with_pcl scanner_core ${PCL_LIBRARIES} gtest_main)
  target_include_directories(test_pcd_with_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

  file(GLOB SIM_TESTS CONFIGURE_DEPENDS test/sim/*.cpp)
  catkin_add_gtest(test_sim ${SIM_TESTS})
  # The target tests detect the rendered tags with libapriltag itself.
  target_link_libraries(test_sim scanner_sim PkgConfig::APRILTAG gtest_main)
  target_compile_definitions(test_sim PRIVATE ${SCANNER_TEST_DEFS})
  # render_calibration_views is tested end to end by running it.
  add_dependencies(test_sim render_calibration_views)
  target_compile_definitions(test_sim PRIVATE
    SCANNER_RENDER_CALIBRATION_VIEWS="$<TARGET_FILE:render_calibration_views>")

  # The host's device code against the emulated microcontroller on pseudo-terminals (~15 s).
  file(GLOB DEVICES_TESTS CONFIGURE_DEPENDS test/devices/*.cpp)
  catkin_add_gtest(test_devices ${DEVICES_TESTS} TIMEOUT 120)
  target_link_libraries(test_devices scanner_devices gtest_main)

  # The whole calibration in the simulator through the tools (scripts/calibrate_sim.sh), about a
  # minute: its own executable, so that test_sim stays quick.
  catkin_add_gtest(test_calibration_pipeline test/calibration/test_calibration_pipeline.cpp
    TIMEOUT 900)
  target_link_libraries(test_calibration_pipeline scanner_core gtest_main)
  target_compile_definitions(test_calibration_pipeline PRIVATE ${SCANNER_TEST_DEFS}
    SCANNER_TOOLS_DIR="$<TARGET_FILE_DIR:render_calibration_views>")
  add_dependencies(test_calibration_pipeline render_calibration_views calibrate_camera
    calibrate_port calibrate_lasers calibrate_axis calibration_merge)

  find_package(rostest REQUIRED)
  find_package(roslaunch REQUIRED)
  file(GLOB LAUNCH_FILES CONFIGURE_DEPENDS launch/*.launch)
  foreach(launch_file ${LAUNCH_FILES})
    get_filename_component(launch_name ${launch_file} NAME)
    if(launch_name STREQUAL "offline_reconstruct.launch")
      # Its bag and output have no defaults: the check needs values to resolve them.
      roslaunch_add_file_check(${launch_file} USE_TEST_DEPENDENCIES bag:=/tmp/x.bag output:=/tmp/x.ply)
    elseif(launch_name STREQUAL "mobile_scan.launch")
      roslaunch_add_file_check(${launch_file} USE_TEST_DEPENDENCIES)
      roslaunch_add_file_check(${launch_file} USE_TEST_DEPENDENCIES sim:=false)
    elseif(launch_name STREQUAL "scanner_devices.launch")
      roslaunch_add_file_check(${launch_file} USE_TEST_DEPENDENCIES calibration:=/tmp/x.yaml)
    else()
      roslaunch_add_file_check(${launch_file} USE_TEST_DEPENDENCIES)
    endif()
  endforeach()

  add_rostest_gtest(test_sim_node test/ros/sim_node.test test/ros/test_sim_node.cpp)
  target_link_libraries(test_sim_node scanner_ros)
  add_rostest_gtest(test_sim_external test/ros/sim_external.test test/ros/test_sim_external.cpp)
  target_link_libraries(test_sim_external scanner_ros)
  add_rostest_gtest(test_line_extractor test/ros/line_extractor.test
    test/ros/test_line_extractor.cpp)
  target_link_libraries(test_line_extractor scanner_ros)

  add_rostest_gtest(test_rotate_scan test/ros/rotate_scan.test test/ros/test_rotate_scan.cpp)
  target_link_libraries(test_rotate_scan scanner_ros)
  add_rostest_gtest(test_rotate_scan_coded test/ros/rotate_scan_coded.test
                    test/ros/test_rotate_scan_coded.cpp)
  target_link_libraries(test_rotate_scan_coded scanner_ros)
  add_dependencies(test_rotate_scan_coded reconstruct_bag)
  target_compile_definitions(test_rotate_scan_coded PRIVATE
    SCANNER_RECONSTRUCT_BAG="$<TARGET_FILE:reconstruct_bag>")

  # A mobile scan through the nodes, its navigation faulty on purpose (about 1.5 min).
  add_rostest_gtest(test_mobile_scan test/ros/mobile_scan.test test/ros/test_mobile_scan.cpp)
  target_link_libraries(test_mobile_scan scanner_ros)
  add_dependencies(test_mobile_scan reconstruct_bag optimize_trajectory)
  target_compile_definitions(test_mobile_scan PRIVATE
    SCANNER_RECONSTRUCT_BAG="$<TARGET_FILE:reconstruct_bag>"
    SCANNER_OPTIMIZE_TRAJECTORY="$<TARGET_FILE:optimize_trajectory>")

  add_rostest_gtest(test_accumulator test/ros/accumulator.test test/ros/test_accumulator.cpp)
  target_link_libraries(test_accumulator scanner_ros)

  add_rostest_gtest(test_triangulator test/ros/triangulator.test test/ros/test_triangulator.cpp)
  target_link_libraries(test_triangulator scanner_ros)
  add_rostest_gtest(test_calibration_collector test/ros/calibration_collector.test
    test/ros/test_calibration_collector.cpp)
  target_link_libraries(test_calibration_collector scanner_ros)

  # A scan's life on one master of its own: a recorded scan, its replay, another scan, each launch
  # run as a user runs it and ending on its own; then the bag rebuilt and damaged (about 2 min).
  catkin_add_gtest(test_scan_lifecycle test/ros/test_scan_lifecycle.cpp TIMEOUT 1200)
  target_link_libraries(test_scan_lifecycle scanner_ros gtest_main)
  add_dependencies(test_scan_lifecycle reconstruct_bag scan_recorder scanner_sim_node trigger_sync
    laser_controller joint_driver)
  target_compile_definitions(test_scan_lifecycle PRIVATE
    SCANNER_RECONSTRUCT_BAG="$<TARGET_FILE:reconstruct_bag>")

  catkin_add_gtest(test_images_to_bag test/ros/test_images_to_bag.cpp)
  target_link_libraries(test_images_to_bag scanner_ros gtest_main)
  add_dependencies(test_images_to_bag reconstruct_bag images_to_bag)
  target_compile_definitions(test_images_to_bag PRIVATE ${SCANNER_TEST_DEFS}
    SCANNER_RECONSTRUCT_BAG="$<TARGET_FILE:reconstruct_bag>"
    SCANNER_IMAGES_TO_BAG="$<TARGET_FILE:images_to_bag>")

  # The microcontroller's nodes against the firmware inside the simulator, and over serial against
  # the emulated device on pseudo-terminals.
  add_rostest_gtest(test_sim_devices test/ros/sim_devices.test test/ros/test_sim_devices.cpp)
  target_link_libraries(test_sim_devices scanner_ros)
  add_dependencies(test_sim_devices scanner_sim_node trigger_sync laser_controller joint_driver)
  add_rostest_gtest(test_devices_emulated test/ros/devices_emulated.test
    test/ros/test_devices_emulated.cpp)
  target_link_libraries(test_devices_emulated scanner_ros)
  add_dependencies(test_devices_emulated firmware_emulator trigger_sync laser_controller
    joint_driver)
  # mobile_scan.launch on the vehicle (sim:=false) against the emulated device.
  add_rostest_gtest(test_mobile_devices test/ros/mobile_devices.test
    test/ros/test_mobile_devices.cpp)
  target_link_libraries(test_mobile_devices scanner_ros)
  add_dependencies(test_mobile_devices firmware_emulator trigger_sync laser_controller
    joint_driver)

  # The bag reader against bags rosbag writes (no master).
  catkin_add_gtest(test_bag_file test/ros/test_bag_file.cpp)
  target_link_libraries(test_bag_file scanner_ros gtest_main)

  catkin_add_gtest(test_ros_conversions test/ros/test_conversions.cpp)
  target_link_libraries(test_ros_conversions scanner_ros gtest_main)
endif()
