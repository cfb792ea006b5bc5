# calib_control: the daemon's event loop and varlink server (linked into calib_core).

# The interface file is compiled in, so GetInterfaceDescription serves exactly its text.
set(CALIB_CONTROL_IDL ${PROJECT_SOURCE_DIR}/proto/control/io.calibd.varlink)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CALIB_CONTROL_IDL})
file(READ ${CALIB_CONTROL_IDL} CALIB_CONTROL_IDL_TEXT)
configure_file(varlink_idl.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/varlink_idl.cpp @ONLY)

add_library(calib_control STATIC
  event_loop.cpp
  varlink_connection.cpp
  varlink_reply.cpp
  varlink_server.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/varlink_idl.cpp)
target_include_directories(calib_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_control PUBLIC calib_proto nlohmann_json::nlohmann_json Threads::Threads)
calib_target_defaults(calib_control)
