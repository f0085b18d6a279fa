plugins {
    id("com.android.application")
}

android {
    namespace = "dev.sph2d.demo"
    compileSdk = 35
    ndkVersion = "27.2.12479018"

    defaultConfig {
        applicationId = "dev.sph2d.demo"
        // GLES 3 and Vulkan 1.0 are both there from API 26 (Android 8.0).
        minSdk = 26
        targetSdk = 35
        versionCode = 1
        versionName = "0.1.0"
        ndk {
            abiFilters += listOf("arm64-v8a", "x86_64")
        }
    }

    buildTypes {
        getByName("release") {
            isMinifyEnabled = false
            // Sideloading only: sign release builds with the debug key.
            signingConfig = signingConfigs.getByName("debug")
        }
    }

    sourceSets["main"].jniLibs.srcDirs("src/main/jniLibs")
}

// The app's code is libsph2d_android.so: build it with cargo-ndk into jniLibs before
// every build (cargo only rebuilds what changed).
val cargoNdk = tasks.register<Exec>("cargoNdk") {
    workingDir = rootProject.projectDir
    commandLine(
        "cargo", "ndk",
        "-t", "arm64-v8a",
        "-t", "x86_64",
        "--platform", "26",
        "-o", "app/src/main/jniLibs",
        "build", "--release", "-p", "sph2d-android",
    )
}
tasks.named("preBuild") {
    dependsOn(cargoNdk)
}
