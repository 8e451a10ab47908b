//! Without the `zenoh` feature the transport's API exists, and says what to do.

#![cfg(not(feature = "zenoh"))]

use roar_runtime::{Domain, System, TransportError, ZenohConfig};

#[tokio::test]
async fn connect_without_the_feature_says_how_to_rebuild() {
    let system = System::new(Domain::new());
    let err = system
        .connect(ZenohConfig::loopback("sys", None, Vec::new()))
        .await
        .err()
        .expect("not built");
    assert!(matches!(err, TransportError::NotBuilt));
    assert_eq!(
        err.to_string(),
        "built without the `zenoh` feature: rebuild with --features zenoh"
    );
}
