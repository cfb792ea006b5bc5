# mock_device: a simulated IMU speaking the wire protocol over a pseudo-terminal.
