# SPDX-License-Identifier: MIT
# calib_control: the daemon's varlink server (on calib_runtime's event loop).

# The interface file is compiled in, so GetInterfaceDescription serves exactly its text.
set(CALIB_CONTROL_IDL ${PROJECT_SOURCE_DIR}/proto/control/io.calibd.varlink)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CALIB_CONTROL_IDL})
file(READ ${CALIB_CONTROL_IDL} CALIB_CONTROL_IDL_TEXT)
configure_file(varlink_idl.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/varlink_idl.cpp @ONLY)

add_library(calib_control STATIC
  varlink_connection.cpp
  varlink_message.cpp
  varlink_reply.cpp
  varlink_server.cpp
  peer_access.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/varlink_idl.cpp)
target_include_directories(calib_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_control PUBLIC calib_runtime calib_proto nlohmann_json::nlohmann_json Threads::Threads)
calib_target_defaults(calib_control)
