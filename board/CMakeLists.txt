# board: what the Debian package installs beside the executable, and the package itself (CPack, DEB).
include(GNUInstallDirs)
install(FILES common/kinect-perception.service DESTINATION lib/systemd/system)
install(FILES common/60-kinect-perception.rules DESTINATION lib/udev/rules.d)
install(FILES default/config.toml DESTINATION /etc/kinect-perception)
foreach(b rpi4 rpi5 generic-usb-can)
  install(DIRECTORY ${b} DESTINATION share/kinect-perception/boards)
endforeach()
install(FILES ${PROJECT_SOURCE_DIR}/include/kinect_perception_can.h DESTINATION include)
install(FILES ${PROJECT_SOURCE_DIR}/include/kinect_perception_can.dbc
  ${PROJECT_SOURCE_DIR}/include/kinect_perception_can_v1.dbc DESTINATION share/kinect-perception)
# the docs as Debian keeps them: gzip -9n (no name, no time stamp) for anything but the copyright
set(doc ${PROJECT_BINARY_DIR}/doc)
file(GLOB kp_docs ${PROJECT_SOURCE_DIR}/docs/*.md)
set(doc_files)
foreach(src ${PROJECT_SOURCE_DIR}/README.md ${kp_docs} ${CMAKE_CURRENT_SOURCE_DIR}/debian/changelog)
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${doc}/${name}.gz COMMAND ${CMAKE_COMMAND} -E make_directory ${doc}
    COMMAND gzip -9n -c ${src} > ${doc}/${name}.gz DEPENDS ${src} VERBATIM)
  list(APPEND doc_files ${doc}/${name}.gz)
endforeach()
add_custom_target(kp_docs_gz ALL DEPENDS ${doc_files})
install(FILES ${doc_files} ${CMAKE_CURRENT_SOURCE_DIR}/debian/copyright DESTINATION share/doc/kinect-perception)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME kinect-perception)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)  # (CPack would take the build machine's)
endif()
set(CPACK_PACKAGE_CONTACT "kinect-perception developers <maintainers@kinect-perception.example>")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER ${CPACK_PACKAGE_CONTACT})
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Kinect v1 perception firmware for Eurobot robots")
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "Finds the game elements and the opponent in a Kinect v1's depth frames,
30 times a second, and sends them over CAN (SocketCAN) to the robot's motion
controller.
With the systemd unit, the udev rules, the configuration, the CAN protocol's C
header and DBC file, and the board files for Raspberry Pi 4 and 5 and USB CAN
adapters.")
# the libraries by dpkg-shlibdeps; adduser for the group; every name is in Debian 12 and in Debian 13
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, init-system-helpers (>= 1.52)")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils, libpng16-16 | libpng16-16t64")  # replay --report
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_SOURCE_DIR}/debian/postinst
  ${CMAKE_CURRENT_SOURCE_DIR}/debian/prerm ${CMAKE_CURRENT_SOURCE_DIR}/debian/postrm
  ${CMAKE_CURRENT_SOURCE_DIR}/debian/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
